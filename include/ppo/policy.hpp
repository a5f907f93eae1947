/// \file
/// Deployment: a trained policy (actor weights, log σ, observation normaliser) loaded from the
/// policy export of PPO::export_policy, acting deterministically (the Gaussian mean) without
/// allocating per call.
#pragma once

#include <Eigen/Dense>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <ppo/nn.hpp>
#include <ppo/normalizers.hpp>
#include <ppo/serialization.hpp>

namespace ppo {

/// A loaded, ready-to-act policy: one export, or an ensemble of exports of the same network whose
/// deterministic actions are averaged (each member with its own weights and observation
/// normaliser). Averaging clones trained on the same data from different seeds or data sizes cuts
/// the variance of their actions, as bagging does for regressors.
class Policy {
 public:
  /// Loads \p path into the actor structure \p actor (the same layers the trainer used); the file's
  /// structure string, tensor names, shapes and dtypes must all match, else ppo::Error says which.
  Policy(std::unique_ptr<Layer<float>> actor, const std::string& path) { members_.emplace_back(std::move(actor), path); }

  /// An ensemble: loads each of \p paths (at least one) into an actor from \p make_actor (the same
  /// layers for all). \throws Error naming the file whose structure or action width differs from
  /// the first's.
  Policy(const std::function<std::unique_ptr<Layer<float>>()>& make_actor, const std::vector<std::string>& paths) {
    if (paths.empty()) throw Error("Policy: an ensemble needs at least one export");
    members_.reserve(paths.size());
    for (const std::string& p : paths) {
      members_.emplace_back(make_actor(), p);
      if (members_.back().act_dim != members_.front().act_dim || members_.back().net.in_dim() != members_.front().net.in_dim())
        throw Error("'" + p + "': observation / action widths " + std::to_string(members_.back().net.in_dim()) + " / " +
                    std::to_string(members_.back().act_dim) + " differ from '" + paths.front() + "''s " +
                    std::to_string(members_.front().net.in_dim()) + " / " + std::to_string(members_.front().act_dim));
    }
    sum_.resize(act_dim());
  }

  /// Observation width.
  Index obs_dim() const { return members_.front().net.in_dim(); }
  /// Action width.
  Index act_dim() const { return members_.front().act_dim; }
  /// Exports averaged (1: a single policy).
  Index members() const { return static_cast<Index>(members_.size()); }
  /// The raw log σ the policy was trained to (for stochastic use by the caller; an ensemble's first member's).
  const Eigen::VectorXf& log_std() const { return members_.front().log_std; }

  /// The deterministic action (mean; an ensemble's: the mean of its members' means) for raw
  /// observation \p obs into \p action. No allocation.
  void act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> action) {
    if (obs.size() != obs_dim() || action.size() != act_dim())
      throw Error("Policy::act: observation " + std::to_string(obs.size()) + " / action " + std::to_string(action.size()) +
                  " sizes, expected " + std::to_string(obs_dim()) + " / " + std::to_string(act_dim()));
    if (members_.size() == 1) {
      members_.front().act(obs, action);
    } else {
      sum_.setZero();
      for (Member& m : members_) {
        m.act(obs, action);
        sum_ += action;
      }
      action = sum_ / static_cast<float>(members_.size());
    }
    if (!action.allFinite()) throw Error("Policy::act: non-finite action (non-finite observation?)");
  }

 private:
  // One export: its network, weights, log σ and normaliser, and the workspace of its passes.
  struct Member {
    Member(std::unique_ptr<Layer<float>> actor, const std::string& path) : net("actor", std::move(actor)) {
      const SafetensorsFile f = SafetensorsFile::load(path);
      if (f.metadata("format") != "ppo-policy")
        throw Error("'" + path + "': not a ppo policy export (metadata format '" + f.metadata("format") + "')");
      if (f.metadata("spec") != net.spec())
        throw Error("'" + path + "': network structure differs: file has '" + f.metadata("spec") + "', expected '" +
                    net.spec() + "'");
      try {
        act_dim = std::stol(f.metadata("act_dim", "x"));
        obs_clip = std::stod(f.metadata("obs_clip", "x"));
      } catch (const std::exception&) {
        throw Error("'" + path + "': metadata act_dim / obs_clip missing or not numbers");
      }
      if (act_dim < 1 || act_dim > net.out_dim()) throw Error("'" + path + "': act_dim out of range");
      normalize = f.metadata("normalize_obs") == "true";
      params.resize(net.num_params());
      for (const TensorInfo& t : net.tensors())
        f.read(t.name, std::vector<std::int64_t>(t.shape.begin(), t.shape.end()), params.data() + t.offset, t.size());
      if (!params.allFinite()) throw Error("'" + path + "': non-finite weights");
      log_std.resize(act_dim);
      f.read("actor.log_std", {act_dim}, log_std.data(), act_dim);
      Eigen::VectorXd mean(net.in_dim()), var(net.in_dim());
      double count = 0;
      f.read("obs_norm.mean", {net.in_dim()}, mean.data(), mean.size());
      f.read("obs_norm.var", {net.in_dim()}, var.data(), var.size());
      f.read("obs_norm.count", {1}, &count, 1);
      norm.reset(net.in_dim());
      norm.set(mean, var, count);
      net.reserve(ws, 1);
      x.resize(net.in_dim(), 1);
    }
    void act(const Eigen::Ref<const Eigen::VectorXf>& obs, Eigen::Ref<Eigen::VectorXf> action) {
      if (normalize) norm.normalize(obs, x, obs_clip);
      else x.col(0) = obs;
      auto y = net.forward(params.data(), ws, x);
      action = y.col(0).head(act_dim);
    }
    Network<float> net;
    Eigen::VectorXf params, log_std;
    RunningMeanStd norm;
    Workspace<float> ws;
    Eigen::MatrixXf x;
    Index act_dim = 0;
    double obs_clip = 0;
    bool normalize = false;
  };
  std::vector<Member> members_;
  Eigen::VectorXf sum_;
};

}  // namespace ppo
