/// \file
/// Deployment: a trained policy (actor weights, log σ, observation normaliser) loaded from the
/// policy export of PPO::export_policy, acting deterministically (the Gaussian mean) without
/// allocating per call.
#pragma once

#include <Eigen/Dense>

#include <memory>
#include <string>
#include <utility>

#include <ppo/nn.hpp>
#include <ppo/normalizers.hpp>
#include <ppo/serialization.hpp>

namespace ppo {

/// A loaded, ready-to-act policy.
class Policy {
 public:
  /// Loads \p path into the actor structure \p actor (the same layers the trainer used); the file's
  /// structure string, tensor names, shapes and dtypes must all match, else ppo::Error says which.
  Policy(std::unique_ptr<Layer<float>> actor, const std::string& path) : net_("actor", std::move(actor)) {
    const SafetensorsFile f = SafetensorsFile::load(path);
    if (f.metadata("format") != "ppo-policy")
      throw Error("'" + path + "': not a ppo policy export (metadata format '" + f.metadata("format") + "')");
    if (f.metadata("spec") != net_.spec())
      throw Error("'" + path + "': network structure differs: file has '" + f.metadata("spec") + "', expected '" +
                  net_.spec() + "'");
    try {
      act_dim_ = std::stol(f.metadata("act_dim", "x"));
      obs_clip_ = std::stod(f.metadata("obs_clip", "x"));
    } catch (const std::exception&) {
      throw Error("'" + path + "': metadata act_dim / obs_clip missing or not numbers");
    }
    if (act_dim_ < 1 || act_dim_ > net_.out_dim()) throw Error("'" + path + "': act_dim out of range");
    normalize_ = f.metadata("normalize_obs") == "true";
    params_.resize(net_.num_params());
    for (const TensorInfo& t : net_.tensors())
      f.read(t.name, std::vector<std::int64_t>(t.shape.begin(), t.shape.end()), params_.data() + t.offset, t.size());
    if (!params_.allFinite()) throw Error("'" + path + "': non-finite weights");
    log_std_.resize(act_dim_);
    f.read("actor.log_std", {act_dim_}, log_std_.data(), act_dim_);
    Eigen::VectorXd mean(net_.in_dim()), var(net_.in_dim());
    double count = 0;
    f.read("obs_norm.mean", {net_.in_dim()}, mean.data(), mean.size());
    f.read("obs_norm.var", {net_.in_dim()}, var.data(), var.size());
    f.read("obs_norm.count", {1}, &count, 1);
    norm_.reset(net_.in_dim());
    norm_.set(mean, var, count);
    net_.reserve(ws_, 1);
    x_.resize(net_.in_dim(), 1);
  }

  /// Observation width.
  Index obs_dim() const { return net_.in_dim(); }
  /// Action width.
  Index act_dim() const { return act_dim_; }
  /// The raw log σ the policy was trained to (for stochastic use by the caller).
  const Eigen::VectorXf& log_std() const { return log_std_; }

  /// The deterministic action (mean) for raw observation \p obs into \p action. No allocation.
  void act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> action) {
    if (obs.size() != obs_dim() || action.size() != act_dim_)
      throw Error("Policy::act: observation " + std::to_string(obs.size()) + " / action " + std::to_string(action.size()) +
                  " sizes, expected " + std::to_string(obs_dim()) + " / " + std::to_string(act_dim_));
    if (normalize_) norm_.normalize(obs, x_, obs_clip_);
    else x_.col(0) = obs;
    auto y = net_.forward(params_.data(), ws_, x_);
    action = y.col(0).head(act_dim_);
    if (!action.allFinite()) throw Error("Policy::act: non-finite action (non-finite observation?)");
  }

 private:
  Network<float> net_;
  Eigen::VectorXf params_, log_std_;
  RunningMeanStd norm_;
  Workspace<float> ws_;
  Eigen::MatrixXf x_;
  Index act_dim_ = 0;
  double obs_clip_ = 0;
  bool normalize_ = false;
};

}  // namespace ppo
