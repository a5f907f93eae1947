/// \file
/// Actor-critic: a Gaussian policy network (mean), a learnable state-independent log σ and a value
/// network — separate, or one shared network whose last output row is the value. All parameters sit
/// in one flat vector [actor | critic | log σ] with named tensors:
///   actor.<path>.weight / .bias, critic.<path>.weight / .bias, actor.log_std.
#pragma once

#include <Eigen/Dense>

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <ppo/distributions.hpp>
#include <ppo/nn.hpp>

namespace ppo {

/// Policy mean, log σ and value over one flat parameter vector.
template <class S>
class ActorCritic {
 public:
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;               ///< Flat vector.
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;  ///< Batch matrix.
  using CRef = typename Layer<S>::CRef;                          ///< Read-only batch view.

  /// Separate actor (obs → act_dim means) and critic (obs → 1 value) networks.
  ActorCritic(std::unique_ptr<Layer<S>> actor, std::unique_ptr<Layer<S>> critic, double log_std_init = 0.0)
      : actor_("actor", std::move(actor)), act_dim_(actor_.out_dim()) {
    critic_.emplace("critic", std::move(critic));
    if (critic_->out_dim() != 1) throw Error("ActorCritic: the critic must have one output");
    if (critic_->in_dim() != actor_.in_dim()) throw Error("ActorCritic: actor and critic inputs differ");
    finish(log_std_init);
  }
  /// One shared network (obs → act_dim means + 1 value in its last row).
  ActorCritic(std::unique_ptr<Layer<S>> shared, double log_std_init = 0.0)
      : actor_("actor", std::move(shared)), act_dim_(actor_.out_dim() - 1) {
    if (act_dim_ < 1) throw Error("ActorCritic: a shared network needs act_dim + 1 ≥ 2 outputs");
    finish(log_std_init);
  }

  /// Observation width.
  Index obs_dim() const { return actor_.in_dim(); }
  /// Action width.
  Index act_dim() const { return act_dim_; }
  /// True for one network with a value row.
  bool shared() const { return !critic_.has_value(); }
  /// The actor network (with the value row when shared()).
  const Network<S>& actor() const { return actor_; }
  /// The critic network (only when !shared()).
  const Network<S>& critic() const { return *critic_; }
  /// The distribution (clamp bounds of log σ).
  DiagGaussian<S>& distribution() { return dist_; }
  /// The distribution (read-only).
  const DiagGaussian<S>& distribution() const { return dist_; }
  /// All parameters [actor | critic | log σ].
  Vec& params() { return params_; }
  /// All parameters (read-only).
  const Vec& params() const { return params_; }
  /// Named tensors with offsets into params().
  const std::vector<TensorInfo>& tensors() const { return tensors_; }
  /// Offset of the critic's parameters.
  Index critic_offset() const { return actor_.num_params(); }
  /// Offset of log σ.
  Index log_std_offset() const { return params_.size() - act_dim_; }
  /// The raw (unclamped) log σ parameters.
  Eigen::Map<const Vec> log_std() const { return Eigen::Map<const Vec>(params_.data() + log_std_offset(), act_dim_); }

  /// Re-initialises every parameter from \p rng (orthogonal weights, zero biases, log σ = init).
  void init(Rng& rng, double log_std_init) {
    actor_.init(params_.data(), rng);
    if (critic_) critic_->init(params_.data() + critic_offset(), rng);
    params_.tail(act_dim_).setConstant(S(log_std_init));
  }

  /// Per-thread buffers for passes of up to a capacity of samples.
  struct Work {
    Workspace<S> actor, critic;                         ///< Network workspaces.
    Mat dout_actor, dout_critic;                        ///< Output gradients.
  };
  /// Sizes \p w for \p capacity samples.
  void reserve(Work& w, Index capacity) const {
    actor_.reserve(w.actor, capacity);
    w.dout_actor.setZero(actor_.out_dim(), capacity);
    if (critic_) {
      critic_->reserve(w.critic, capacity);
      w.dout_critic.setZero(1, capacity);
    }
  }
  /// Forward pass; mean() and value() read the results.
  void forward(Work& w, const CRef& obs) const {
    actor_.forward(params_.data(), w.actor, obs);
    if (critic_) critic_->forward(params_.data() + critic_offset(), w.critic, obs);
  }
  /// Means (act_dim × n) of the last forward.
  auto mean(Work& w, Index n) const { return w.actor.output.topLeftCorner(act_dim_, n); }
  /// Values (1 × n) of the last forward.
  auto value(Work& w, Index n) const {
    return critic_ ? w.critic.output.template block<1, Eigen::Dynamic>(0, 0, 1, n)
                   : w.actor.output.template block<1, Eigen::Dynamic>(act_dim_, 0, 1, n);
  }
  /// Gradient buffers for the last forward's outputs: ∂L/∂mean.
  auto dmean(Work& w, Index n) const { return w.dout_actor.topLeftCorner(act_dim_, n); }
  /// ∂L/∂value buffer.
  auto dvalue(Work& w, Index n) const {
    return critic_ ? w.dout_critic.template block<1, Eigen::Dynamic>(0, 0, 1, n)
                   : w.dout_actor.template block<1, Eigen::Dynamic>(act_dim_, 0, 1, n);
  }
  /// Backward of the last forward with the gradients in dmean()/dvalue(); accumulates into \p grad
  /// (same layout as params(); log σ gradients are the caller's).
  void backward(Work& w, const CRef& obs, S* grad) const {
    const Index n = obs.cols();
    actor_.backward(params_.data(), w.actor, obs, w.dout_actor.leftCols(n), grad);
    if (critic_)
      critic_->backward(params_.data() + critic_offset(), w.critic, obs, w.dout_critic.leftCols(n),
                        grad + critic_offset());
  }
  /// Structure description (actor; critic).
  std::string spec() const { return actor_.spec() + (critic_ ? ";critic=" + critic_->spec() : ";shared"); }

 private:
  void finish(double log_std_init) {
    tensors_ = actor_.tensors();
    if (critic_)
      for (TensorInfo t : critic_->tensors()) {
        t.offset += actor_.num_params();
        tensors_.push_back(t);
      }
    const Index n = actor_.num_params() + (critic_ ? critic_->num_params() : 0);
    tensors_.push_back({"actor.log_std", {act_dim_}, n});
    params_.setZero(n + act_dim_);
    params_.tail(act_dim_).setConstant(S(log_std_init));
  }
  Network<S> actor_;
  std::optional<Network<S>> critic_;
  Index act_dim_;
  DiagGaussian<S> dist_;
  Vec params_;
  std::vector<TensorInfo> tensors_;
};

}  // namespace ppo
