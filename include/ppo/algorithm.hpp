/// \file
/// Proximal policy optimisation (Schulman et al. 2017) for any environment type.
///
/// The environment concept (see README):
/// \code
///   struct MyEnv {
///     ppo::Index obs_dim() const;
///     ppo::Index act_dim() const;
///     Eigen::VectorXf reset(std::uint64_t seed);           // first observation of an episode
///     ppo::StepResult step(const Eigen::VectorXf& action); // {observation, reward, terminated, truncated}
///   };
/// \endcode
/// `terminated`: the episode ended in a terminal state (no bootstrap); `truncated`: it was cut off
/// (time limit), and the value of its final observation is bootstrapped. After either, the trainer
/// calls reset() with a fresh seed derived from the configuration seed, the environment index and
/// the episode count. Actions passed to step() are the unclipped Gaussian samples.
///
/// One update reads top to bottom like the algorithm: collect() a rollout of `horizon` steps in every
/// environment, bootstrap, gae(), normalise, then `epochs` × shuffled minibatches of clipped
/// surrogate + clipped value loss − entropy bonus (+ bounds loss), global gradient-norm clip, Adam,
/// learning-rate schedule. Gradients of a minibatch are computed in fixed shards of `shard_size`
/// samples and reduced in shard order, so results are bit-identical for any thread count.
///
/// Data-parallel runs (see ppo/collective.hpp, ppo/mpi.hpp): every process (rank) constructs a PPO
/// with its own environments and the same configuration, and passes the same Collective. Each rank
/// collects its own rollouts; observation, value and return statistics are merged over all ranks
/// at every update of them; episode counters, advantage normalisation, the loss divisor and the KL of
/// the adaptive schedule are global; minibatch gradients are summed over ranks before the norm clip
/// and Adam. Every rank therefore holds the same parameters after every step (checked in tests).
/// Environments are numbered globally: rank r's environment e is number o_r + e, o_r the environment
/// count of the ranks before it, and its action noise and episode seeds are those environment e'
/// = o_r + e would have in one process with all environments. K ranks × E environments thus sample
/// like one process with K·E environments; env_steps() counts all ranks' steps. The minibatch shuffle
/// uses the same generator on every rank, each over its own samples.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <ppo/actor_critic.hpp>
#include <ppo/collective.hpp>
#include <ppo/losses.hpp>
#include <ppo/normalizers.hpp>
#include <ppo/optim.hpp>
#include <ppo/rng.hpp>
#include <ppo/serialization.hpp>
#include <ppo/thread_pool.hpp>

namespace ppo {

/// What an environment's step() returns.
struct StepResult {
  Eigen::VectorXf observation;  ///< Observation after the step (the final one when the episode ends).
  float reward = 0;             ///< Reward of the step.
  bool terminated = false;      ///< Terminal state reached: no bootstrapping.
  bool truncated = false;       ///< Cut off (time limit): bootstrap with V(observation).
};

/// Hyper-parameters. Defaults follow rl-games as the thesis used it (Table 3.6: ε 0.2, γ 0.99,
/// λ 0.95, lr 5e-4) and rl-games' IsaacGym configurations for the rest.
struct PPOConfig {
  Index horizon = 32;            ///< Steps per environment per update (rl-games horizon_length).
  int epochs = 5;                ///< Passes over each rollout (rl-games mini_epochs).
  Index minibatch_size = 1024;   ///< Samples per gradient step (the last minibatch may be smaller).
  Index shard_size = 256;        ///< Samples per gradient shard (threads' unit of work; fixes the arithmetic).
  double gamma = 0.99;           ///< Discount γ (thesis).
  double lambda = 0.95;          ///< GAE λ (thesis).
  LossCoefficients loss;         ///< Clip ε, value clipping, loss weights.
  double lr = 5e-4;              ///< Initial learning rate (thesis).
  LrSchedule schedule = LrSchedule::kAdaptiveKl;  ///< rl-games "adaptive".
  double kl_target = 0.008;      ///< Adaptive schedule's KL target (rl-games kl_threshold).
  double max_grad_norm = 1.0;    ///< Global gradient-norm clip (rl-games grad_norm); ≤ 0: off.
  bool normalize_advantage = true;  ///< Zero-mean unit-variance advantages per minibatch.
  bool normalize_obs = true;     ///< Running observation normalisation (rl-games normalize_input).
  double obs_clip = 5.0;         ///< Clip of normalised observations (rl-games clip_observations 5).
  bool normalize_value = true;   ///< The critic predicts normalised returns (rl-games normalize_value).
  bool scale_rewards = false;    ///< Divide rewards by the running std of the discounted return.
  double log_std_init = 0.0;     ///< Initial log σ (σ = 1).
  int threads = 1;               ///< Worker threads (the caller included).
  std::uint64_t seed = 0;        ///< Seed of every random choice (initialisation, actions, shuffles, resets).
};

/// Diagnostics of one update.
struct UpdateStats {
  std::int64_t update = 0;          ///< Updates done, this one included.
  std::int64_t env_steps = 0;       ///< Environment steps done in all.
  std::int64_t episodes = 0;        ///< Episodes completed during this rollout.
  double mean_return = 0;           ///< Mean undiscounted return of those episodes (NaN if none).
  double mean_length = 0;           ///< Their mean length (NaN if none).
  double policy_loss = 0;           ///< Mean clipped surrogate.
  double value_loss = 0;            ///< Mean value loss (normalised space when normalize_value).
  double bounds_loss = 0;           ///< Mean bounds loss.
  double entropy = 0;               ///< Policy entropy (per sample).
  double approx_kl = 0;             ///< Mean KL estimate over the minibatches.
  double clip_fraction = 0;         ///< Mean fraction of clipped ratios.
  double explained_variance = 0;    ///< Of the rollout's values for its returns.
  double grad_norm = 0;             ///< Mean global gradient norm before clipping.
  double lr = 0;                    ///< Learning rate at the end of the update.
  double mean_std = 0;              ///< Mean σ of the policy.
  double collect_seconds = 0;       ///< Wall time of the rollout.
  double learn_seconds = 0;         ///< Wall time of the learning phase.
  double steps_per_second = 0;      ///< Rollout steps / (collect + learn) seconds.
};

/// Options of behaviour cloning (PPO::clone): a warm start of the policy from demonstrations.
struct CloneConfig {
  int epochs = 30;               ///< Passes over the demonstrations.
  Index minibatch_size = 256;    ///< Samples per gradient step (the last minibatch may be smaller).
  double lr = 1e-3;              ///< Adam learning rate (a fresh optimiser: PPO's own moments stay untouched).
  double max_grad_norm = 1.0;    ///< Global gradient-norm clip; ≤ 0: off.
  /// log σ of every action after cloning (the exploration of a PPO fine-tune that follows); NaN:
  /// unchanged (the configured log_std_init).
  double log_std = -1.0;
  /// Fraction of the demonstrations (the last columns) kept out of training to measure the fit on
  /// data the network did not see (CloneStats::validation_loss); 0: none.
  double validation_fraction = 0.0;
  /// Decoupled weight decay λ (AdamW, Loshchilov & Hutter 2019): after every Adam step the actor's
  /// parameters (weights and biases; not log σ, not a separate critic; with a shared trunk, the
  /// whole network) are scaled by 1 − lr·λ. Regularises a clone that fits its demonstrations far
  /// better than held-back ones; 0: off.
  double weight_decay = 0.0;
  /// Standard deviation of Gaussian noise added to every entry of each training minibatch's
  /// observations after normalisation (so in units of each entry's running standard deviation
  /// where PPOConfig::normalize_obs is on; raw units otherwise), drawn from the trainer's seeded
  /// generator: a fresh draw every minibatch, none on the loss evaluations. Regularises a clone
  /// that memorises its demonstrations' scenes (Bishop 1995: training with input noise is a
  /// Tikhonov penalty on the network's input gradient); 0: off.
  double input_noise = 0.0;

  /// \throws Error naming the field out of range.
  void validate() const {
    if (epochs < 1) throw Error("CloneConfig::epochs must be >= 1");
    if (minibatch_size < 1) throw Error("CloneConfig::minibatch_size must be >= 1");
    if (!(lr > 0 && std::isfinite(lr))) throw Error("CloneConfig::lr must be positive");
    if (!(validation_fraction >= 0 && validation_fraction < 1)) throw Error("CloneConfig::validation_fraction must be in [0, 1)");
    if (!(weight_decay >= 0 && std::isfinite(weight_decay) && lr * weight_decay < 1))
      throw Error("CloneConfig::weight_decay must be >= 0 with lr * weight_decay < 1");
    if (!(input_noise >= 0 && std::isfinite(input_noise))) throw Error("CloneConfig::input_noise must be finite and >= 0");
  }
};

/// What behaviour cloning reports: the weighted mean squared error of the policy mean,
/// Σ w (μ − a)² / Σ w, after every epoch.
struct CloneStats {
  std::vector<double> train_loss;       ///< On the training columns, after each epoch.
  std::vector<double> validation_loss;  ///< On the held-back columns, after each epoch (empty without them).
  Index train_samples = 0;              ///< Columns trained on.
};

/// The PPO trainer over environments of type Env (float32 networks).
template <class Env>
class PPO {
 public:
  using Mat = Eigen::MatrixXf;  ///< Batch matrix.
  using Vec = Eigen::VectorXf;  ///< Flat vector.

  /// Trains \p model on \p envs with \p config; initialises the model's parameters from config.seed.
  /// \p comm: the processes of a data-parallel run (null: this process alone). Collective: in a
  /// data-parallel run every rank constructs its PPO at the same point, with the same configuration
  /// and network.
  PPO(std::vector<Env> envs, ActorCritic<float> model, PPOConfig config, std::shared_ptr<Collective> comm = nullptr)
      : envs_(std::move(envs)), model_(std::move(model)), cfg_(config), pool_(config.threads), rng_(config.seed),
        comm_(comm ? std::move(comm) : std::make_shared<SingleProcess>()) {
    E_ = static_cast<Index>(envs_.size());
    if (E_ == 0) throw Error("PPO: no environments" + rank_suffix());
    if (cfg_.horizon < 1 || cfg_.epochs < 1 || cfg_.minibatch_size < 1 || cfg_.shard_size < 1)
      throw Error("PPO: horizon, epochs, minibatch_size and shard_size must be positive");
    layout_ranks();
    for (Index e = 0; e < E_; ++e) {
      if (envs_[e].obs_dim() != model_.obs_dim() || envs_[e].act_dim() != model_.act_dim())
        throw Error("PPO: environment " + std::to_string(e) + " has obs/act dims " + std::to_string(envs_[e].obs_dim()) +
                    "/" + std::to_string(envs_[e].act_dim()) + ", the model " + std::to_string(model_.obs_dim()) + "/" +
                    std::to_string(model_.act_dim()));
    }
    const Index D = model_.obs_dim(), A = model_.act_dim(), N = E_ * cfg_.horizon;
    Rng init_rng(derive_seed(cfg_.seed, 0x1417));
    model_.init(init_rng, cfg_.log_std_init);
    adam_.resize(model_.params().size());
    sched_.kind = cfg_.schedule, sched_.initial = sched_.lr = cfg_.lr, sched_.kl_target = cfg_.kl_target;
    obs_norm_.reset(D);
    value_norm_.reset(1);
    ret_norm_.reset(1);
    obs_.resize(D, N), act_.resize(A, N);
    logp_.resize(N), val_.resize(N), rew_.resize(N), next_value_.resize(N), adv_.resize(N), ret_.resize(N);
    value_scaled_.resize(N), return_scaled_.resize(N);
    term_.assign(N, 0), trunc_.assign(N, 0);
    raw_.resize(D, E_), cur_.resize(D, E_), final_raw_.resize(D, E_), step_act_.resize(A, E_);
    ep_return_.assign(E_, 0.0), ep_length_.assign(E_, 0), ep_count_.assign(E_, 0), disc_ret_.assign(E_, 0.0);
    env_rng_.clear();
    for (Index e = 0; e < E_; ++e) env_rng_.emplace_back(derive_seed(cfg_.seed, 0x10000 + offset_ + e));
    const Index cap = std::max<Index>(cfg_.shard_size, 1);
    work_.resize(pool_.size());
    for (auto& w : work_) model_.reserve(w, cap);
    const Index shards = (std::min(cfg_.minibatch_size, N) + cap - 1) / cap;
    shard_grad_.assign(std::max<Index>(shards, 1), Vec::Zero(model_.params().size()));
    shard_dlog_.assign(shard_grad_.size(), Vec::Zero(A));
    shard_stats_.resize(shard_grad_.size());
    shard_work_.resize(shard_grad_.size());
    for (auto& r : shard_work_) r.resize(1, cap);
    grad_.setZero(model_.params().size());
    mb_obs_.resize(D, std::min(cfg_.minibatch_size, N)), mb_act_.resize(A, mb_obs_.cols());
    mb_scalars_.resize(4, mb_obs_.cols());
    perm_.resize(N);
    // Rank 0's initial parameters everywhere (they agree already when every rank seeds alike).
    comm_->broadcast(model_.params().data(), sizeof(float) * static_cast<std::size_t>(model_.params().size()), 0);
    reset_all();
  }

  /// Number of environments of this process.
  Index num_envs() const { return E_; }
  /// Number of environments of all ranks together.
  Index global_envs() const { return E_global_; }
  /// Global number of this process's first environment (0 in a single process).
  Index env_offset() const { return offset_; }
  /// The processes of this run (a SingleProcess when none was given).
  Collective& collective() const { return *comm_; }
  /// The model being trained.
  const ActorCritic<float>& model() const { return model_; }
  /// The model (mutable: e.g. to set log σ clamps).
  ActorCritic<float>& model() { return model_; }
  /// The configuration.
  const PPOConfig& config() const { return cfg_; }
  /// Observation statistics.
  const RunningMeanStd& obs_normalizer() const { return obs_norm_; }
  /// The environments.
  std::vector<Env>& envs() { return envs_; }
  /// Environment steps done (by all ranks together).
  std::int64_t env_steps() const { return steps_; }
  /// Updates done.
  std::int64_t updates() const { return updates_; }
  /// Current learning rate.
  double lr() const { return sched_.lr; }

  /// One update: collect, bootstrap, GAE, learn. Returns its diagnostics.
  UpdateStats update(std::int64_t planned_updates = 0) {
    UpdateStats st;
    const auto t0 = std::chrono::steady_clock::now();
    collect(st);
    const auto t1 = std::chrono::steady_clock::now();
    advantages(st);
    sched_.on_update(updates_, planned_updates);
    learn(st);
    const auto t2 = std::chrono::steady_clock::now();
    ++updates_;
    st.update = updates_;
    st.env_steps = steps_;
    st.lr = sched_.lr;
    st.mean_std = model_.log_std().unaryExpr([&](float x) { return std::exp(model_.distribution().clamped(x)); }).mean();
    st.collect_seconds = std::chrono::duration<double>(t1 - t0).count();
    st.learn_seconds = std::chrono::duration<double>(t2 - t1).count();
    st.steps_per_second = static_cast<double>(E_global_ * cfg_.horizon) / std::max(1e-9, st.collect_seconds + st.learn_seconds);
    return st;
  }

  /// Runs as many whole updates as fit in \p total_steps environment steps (at least one), so the
  /// budget is never exceeded; \p on_update(stats) after each (return false from it to stop early).
  template <class Callback>
  void train(std::int64_t total_steps, Callback&& on_update) {
    const std::int64_t per = E_global_ * cfg_.horizon;
    const std::int64_t planned = updates_ + std::max<std::int64_t>(1, (total_steps - steps_) / per);
    while (updates_ < planned) {
      const UpdateStats st = update(planned);
      if (!on_update(st)) break;
    }
  }
  /// Runs as many whole updates as fit in \p total_steps environment steps (at least one).
  void train(std::int64_t total_steps) {
    train(total_steps, [](const UpdateStats&) { return true; });
  }

  /// Writes the whole training state (weights, Adam moments, normalisers, RNG states, counters) as
  /// safetensors, atomically. Environments are not saved: on load every environment starts a new episode.
  /// Collective: every rank calls it; rank 0 gathers the environments' generator states and writes
  /// the file (a file of K ranks × E environments equals one of a single process with K·E); if the
  /// write fails, every rank throws.
  void save_checkpoint(const std::string& path) const {
    std::vector<std::uint64_t> mine;
    for (const auto& r : env_rng_) mine.insert(mine.end(), r.state().begin(), r.state().end());
    for (Index e = 0; e < E_; ++e) mine.push_back(static_cast<std::uint64_t>(ep_count_[e]));
    const std::vector<std::uint64_t> all = comm_->allgather(mine);
    std::vector<std::uint64_t> env_states;
    std::vector<std::int64_t> counts;
    for (std::size_t r = 0, at = 0; r < env_counts_.size(); ++r) {
      const std::size_t n = static_cast<std::size_t>(env_counts_[r]);
      env_states.insert(env_states.end(), all.begin() + at, all.begin() + at + 4 * n);
      for (std::size_t e = 0; e < n; ++e) counts.push_back(static_cast<std::int64_t>(all[at + 4 * n + e]));
      at += 5 * n;
    }
    std::uint8_t ok = 1;
    std::string why;
    if (comm_->rank() == 0) {
      try {
        write_checkpoint(path, env_states, counts);
      } catch (const std::exception& e) {
        ok = 0, why = e.what();
      }
    }
    comm_->broadcast(&ok, 1, 0);
    if (!ok) throw Error(comm_->rank() == 0 ? why : "'" + path + "': rank 0 failed to write the checkpoint");
  }

  /// Restores a checkpoint of save_checkpoint() (including the run's seed, so episode seeds continue
  /// its sequence); everything is validated before anything changes. In a data-parallel run every
  /// rank reads the file (a shared file system or a copy per node); its environment count must be
  /// that of all ranks together, and each rank takes its own environments' states.
  void load_checkpoint(const std::string& path) {
    const SafetensorsFile f = SafetensorsFile::load(path);
    if (f.metadata("format") != "ppo-checkpoint")
      throw Error("'" + path + "': not a ppo checkpoint (metadata format '" + f.metadata("format") + "')");
    if (f.metadata("spec") != model_.spec())
      throw Error("'" + path + "': network structure differs: file has '" + f.metadata("spec") + "', model is '" +
                  model_.spec() + "'");
    Vec p(model_.params().size()), m(p.size()), v(p.size());
    for (const TensorInfo& t : model_.tensors()) {
      f.read(t.name, shape64(t.shape), p.data() + t.offset, t.size());
      f.read("optim.m." + t.name, shape64(t.shape), m.data() + t.offset, t.size());
      f.read("optim.v." + t.name, shape64(t.shape), v.data() + t.offset, t.size());
    }
    if (!p.allFinite() || !m.allFinite() || !v.allFinite()) throw Error("'" + path + "': non-finite parameters or moments");
    std::int64_t counters[3];
    f.read("progress.counters", {3}, counters, 3);
    double lr = 0;
    f.read("optim.lr", {1}, &lr, 1);
    RunningMeanStd on = read_norm(f, "obs_norm", model_.obs_dim()), vn = read_norm(f, "value_norm", 1),
                   rn = read_norm(f, "reward_scale", 1);
    std::array<std::uint64_t, 4> rs;
    f.read("rng.state", {4}, rs.data(), 4);
    std::uint64_t seed = 0;
    f.read("rng.seed", {1}, &seed, 1);
    std::vector<std::uint64_t> es(4 * E_global_);
    f.read("rng.envs", {E_global_, 4}, es.data(), es.size());
    std::vector<std::int64_t> counts(E_global_);
    f.read("progress.episodes", {E_global_}, counts.data(), counts.size());
    // Everything read and valid: commit.
    model_.params() = p;
    adam_.m() = m, adam_.v() = v, adam_.steps() = counters[0];
    steps_ = counters[1], updates_ = counters[2];
    sched_.lr = lr;
    obs_norm_ = on, value_norm_ = vn, ret_norm_ = rn;
    rng_.set_state(rs);
    cfg_.seed = seed;  // episode seeds continue the saved run's sequence
    for (Index e = 0; e < E_; ++e) {
      const std::size_t g = static_cast<std::size_t>(offset_ + e);
      env_rng_[e].set_state({es[4 * g], es[4 * g + 1], es[4 * g + 2], es[4 * g + 3]});
      ep_count_[e] = counts[g];
    }
    reset_all(false);
  }

  /// Writes the policy alone (actor weights, log σ, observation normaliser) for ppo::Policy. In a
  /// data-parallel run rank 0 writes it and the other ranks return at once (not collective).
  void export_policy(const std::string& path) const {
    if (comm_->rank() != 0) return;
    SafetensorsWriter w;
    w.metadata("format", "ppo-policy");
    w.metadata("spec", model_.actor().spec());
    w.metadata("act_dim", std::to_string(model_.act_dim()));
    w.metadata("obs_clip", std::to_string(cfg_.normalize_obs ? cfg_.obs_clip : 0.0));
    w.metadata("normalize_obs", cfg_.normalize_obs ? "true" : "false");
    for (const TensorInfo& t : model_.actor().tensors())
      w.add(t.name, shape64(t.shape), model_.params().data() + t.offset, t.size());
    w.add("actor.log_std", {model_.act_dim()}, model_.params().data() + model_.log_std_offset(), model_.act_dim());
    add_norm(w, "obs_norm", obs_norm_);
    w.write(path);
  }

  /// Behaviour cloning: fits the policy mean to demonstrated actions by weighted least squares,
  /// minimising Σ w (μ(o) − a)² / Σ w over \p obs (obs_dim × n raw observations), \p actions
  /// (act_dim × n, in the units step() receives) and \p weights (act_dim × n, ≥ 0: 0 where an
  /// action does not matter, e.g. the hand motion of a step that hands over to the fabric). The
  /// observation statistics first absorb the demonstrations (so the rollouts that follow are
  /// normalised alike); the critic is left as it is. Then log σ is set to config.log_std, and PPO
  /// updates may fine-tune the cloned policy. Deterministic for a seed and thread count.
  /// Data-parallel: every rank passes the same demonstrations; rank 0's result is broadcast.
  /// \throws Error naming the matrix whose size or values are wrong.
  CloneStats clone(const Mat& obs, const Mat& actions, const Mat& weights, const CloneConfig& config) {
    config.validate();
    const Index D = model_.obs_dim(), A = model_.act_dim(), n = obs.cols();
    if (obs.rows() != D) throw Error("PPO::clone: demonstration observations have " + std::to_string(obs.rows()) + " rows, expected " + std::to_string(D));
    if (actions.rows() != A || actions.cols() != n)
      throw Error("PPO::clone: demonstration actions are " + std::to_string(actions.rows()) + " x " + std::to_string(actions.cols()) +
                  ", expected " + std::to_string(A) + " x " + std::to_string(n));
    if (weights.rows() != A || weights.cols() != n)
      throw Error("PPO::clone: demonstration weights are " + std::to_string(weights.rows()) + " x " + std::to_string(weights.cols()) +
                  ", expected " + std::to_string(A) + " x " + std::to_string(n));
    if (n == 0) throw Error("PPO::clone: no demonstrations");
    if (!obs.allFinite()) throw Error("PPO::clone: demonstration observations are not finite");
    if (!actions.allFinite()) throw Error("PPO::clone: demonstration actions are not finite");
    if (!weights.allFinite() || (weights.array() < 0).any()) throw Error("PPO::clone: demonstration weights must be finite and >= 0");
    const Index n_val = static_cast<Index>(std::floor(config.validation_fraction * static_cast<double>(n)));
    const Index n_train = n - n_val;
    if (n_train < 1) throw Error("PPO::clone: validation_fraction leaves no training samples");
    if (cfg_.normalize_obs) obs_norm_.update(obs.leftCols(n_train));
    normalize_obs(raw_, cur_);  // the environments' current observations under the new statistics

    const Index cap = cfg_.shard_size, M = std::min(config.minibatch_size, n_train);
    const Index max_shards = (M + cap - 1) / cap;
    std::vector<Vec> grads(static_cast<std::size_t>(max_shards), Vec::Zero(model_.params().size()));
    std::vector<double> sq(static_cast<std::size_t>(max_shards), 0.0);
    Adam<float> adam(model_.params().size());
    Mat xb(D, M), ab(A, M), wb(A, M);
    // Minibatches are normalised once gathered (normalise_batch): no normalised copy of the
    // demonstrations, which can be gigabytes.
    auto gather = [&](Index k, Index j) { xb.col(j) = obs.col(k), ab.col(j) = actions.col(k), wb.col(j) = weights.col(k); };
    auto normalise_batch = [&](Index m) {
      auto block = xb.leftCols(m);
      normalize_obs(block, block);
    };
    std::vector<Index> perm(static_cast<std::size_t>(n_train));
    std::iota(perm.begin(), perm.end(), Index(0));
    Vec grad(model_.params().size());
    const float decay = static_cast<float>(1.0 - config.lr * config.weight_decay);
    // Weighted squared error of columns [b, b + m) of (X, Act, W), gradient into grads when \p g.
    auto pass = [&](const Mat& X, const Mat& Act, const Mat& W, Index m, double wsum, bool g) {
      const Index shards = (m + cap - 1) / cap;
      pool_.run(shards, [&](std::int64_t s, int w) {
        const Index b = s * cap, len = std::min(cap, m - b);
        auto& work = work_[static_cast<std::size_t>(w)];
        model_.forward(work, X.middleCols(b, len));
        const auto diff = (model_.mean(work, len) - Act.middleCols(b, len)).array();
        sq[static_cast<std::size_t>(s)] = (W.middleCols(b, len).array() * diff.square()).template cast<double>().sum();
        if (!g) return;
        model_.dmean(work, len) = (W.middleCols(b, len).array() * diff * static_cast<float>(2.0 / wsum)).matrix();
        model_.dvalue(work, len).setZero();
        grads[static_cast<std::size_t>(s)].setZero();
        model_.backward(work, X.middleCols(b, len), grads[static_cast<std::size_t>(s)].data());
      });
      double total = 0;
      for (Index s = 0; s < shards; ++s) total += sq[static_cast<std::size_t>(s)];
      return total;
    };
    // Loss over columns [b0, b0 + len) of x, in minibatches.
    auto evaluate = [&](Index b0, Index len) {
      double total = 0, wsum = 0;
      for (Index b = b0; b < b0 + len; b += M) {
        const Index m = std::min(M, b0 + len - b);
        for (Index j = 0; j < m; ++j) gather(b + j, j);
        normalise_batch(m);
        total += pass(xb, ab, wb, m, 1.0, false);
        wsum += weights.middleCols(b, m).template cast<double>().sum();
      }
      return wsum > 0 ? total / wsum : 0.0;
    };
    CloneStats stats;
    stats.train_samples = n_train;
    for (int epoch = 0; epoch < config.epochs; ++epoch) {
      for (Index i = n_train - 1; i > 0; --i) std::swap(perm[static_cast<std::size_t>(i)], perm[rng_.below(static_cast<std::uint64_t>(i) + 1)]);
      for (Index b0 = 0; b0 < n_train; b0 += M) {
        const Index m = std::min(M, n_train - b0);
        for (Index j = 0; j < m; ++j) gather(perm[static_cast<std::size_t>(b0 + j)], j);
        const double wsum = wb.leftCols(m).template cast<double>().sum();
        if (!(wsum > 0)) continue;
        normalise_batch(m);
        if (config.input_noise > 0) {  // one thread, column by column: the same seed, the same draws
          const float sigma = static_cast<float>(config.input_noise);
          for (Index j = 0; j < m; ++j)
            for (Index i = 0; i < D; ++i) xb(i, j) += sigma * static_cast<float>(rng_.normal());
        }
        pass(xb, ab, wb, m, wsum, true);
        grad.setZero();
        for (Index s = 0; s < (m + cap - 1) / cap; ++s) grad += grads[static_cast<std::size_t>(s)];
        grad.tail(A).setZero();  // log σ is not fitted
        clip_grad_norm(grad, config.max_grad_norm);
        adam.step(model_.params(), grad, config.lr);
        if (config.weight_decay > 0) model_.params().head(model_.critic_offset()) *= decay;
      }
      stats.train_loss.push_back(evaluate(0, n_train));
      if (n_val > 0) stats.validation_loss.push_back(evaluate(n_train, n_val));
    }
    if (std::isfinite(config.log_std)) model_.params().tail(A).setConstant(static_cast<float>(config.log_std));
    if (!model_.params().allFinite()) throw Error("PPO::clone: the parameters became non-finite (lower CloneConfig::lr)");
    comm_->broadcast(model_.params().data(), sizeof(float) * static_cast<std::size_t>(model_.params().size()), 0);
    return stats;
  }

  /// Holds the actor (its network and log σ) fixed while updates train the critic alone, e.g.
  /// for a few updates after clone(), so that the first policy gradients of a fine-tune use a
  /// value baseline fitted to the cloned policy instead of an untrained one. \throws Error for
  /// a shared actor-critic network (its trunk is both).
  void set_actor_frozen(bool frozen) {
    if (frozen && model_.shared()) throw Error("PPO::set_actor_frozen: the actor and critic share one network");
    actor_frozen_ = frozen;
    if (frozen) frozen_.resize(model_.params().size());
  }
  /// Whether the actor is held fixed.
  bool actor_frozen() const { return actor_frozen_; }

  /// Deterministic action (the mean) for one raw observation, normalised as in training.
  Vec act_deterministic(const Vec& obs) {
    Mat x(model_.obs_dim(), 1);
    normalize_obs(obs, x);
    model_.forward(work_[0], x);
    return model_.mean(work_[0], 1);
  }

 private:
  std::string rank_suffix() const { return comm_->size() > 1 ? " (rank " + std::to_string(comm_->rank()) + ")" : ""; }

  // Environment numbering and the agreement data-parallel ranks need: the same horizon, epochs,
  // minibatches per epoch and network on every rank.
  void layout_ranks() {
    const Index N = E_ * cfg_.horizon, M = std::min(cfg_.minibatch_size, N);
    const std::vector<std::uint64_t> mine = {static_cast<std::uint64_t>(E_), static_cast<std::uint64_t>(cfg_.horizon),
                                             static_cast<std::uint64_t>(cfg_.epochs), static_cast<std::uint64_t>((N + M - 1) / M),
                                             static_cast<std::uint64_t>(model_.params().size())};
    const std::vector<std::uint64_t> all = comm_->allgather(mine);
    if (all.size() != mine.size() * static_cast<std::size_t>(comm_->size()))
      throw Error("PPO: ranks disagree on the layout exchange" + rank_suffix());
    env_counts_.clear();
    offset_ = 0, E_global_ = 0;
    const char* names[] = {"", "horizon", "epochs", "minibatches per epoch", "parameter count"};
    for (int r = 0; r < comm_->size(); ++r) {
      const std::uint64_t* x = all.data() + mine.size() * static_cast<std::size_t>(r);
      for (std::size_t k = 1; k < mine.size(); ++k)
        if (x[k] != mine[k])
          throw Error("PPO: rank " + std::to_string(r) + " has " + names[k] + " " + std::to_string(x[k]) + ", rank " +
                      std::to_string(comm_->rank()) + " " + std::to_string(mine[k]) +
                      " (data-parallel ranks need the same horizon, epochs, minibatches per epoch and network)");
      env_counts_.push_back(static_cast<Index>(x[0]));
      if (r < comm_->rank()) offset_ += static_cast<Index>(x[0]);
      E_global_ += static_cast<Index>(x[0]);
    }
  }

  void write_checkpoint(const std::string& path, const std::vector<std::uint64_t>& env_states,
                        const std::vector<std::int64_t>& counts) const {
    SafetensorsWriter w;
    w.metadata("format", "ppo-checkpoint");
    w.metadata("spec", model_.spec());
    for (const TensorInfo& t : model_.tensors()) {
      w.add(t.name, shape64(t.shape), model_.params().data() + t.offset, t.size());
      w.add("optim.m." + t.name, shape64(t.shape), adam_.m().data() + t.offset, t.size());
      w.add("optim.v." + t.name, shape64(t.shape), adam_.v().data() + t.offset, t.size());
    }
    const std::int64_t counters[3] = {adam_.steps(), steps_, updates_};
    w.add("progress.counters", {3}, counters, 3);
    w.add("optim.lr", {1}, &sched_.lr, 1);
    add_norm(w, "obs_norm", obs_norm_);
    add_norm(w, "value_norm", value_norm_);
    add_norm(w, "reward_scale", ret_norm_);
    w.add("rng.state", {4}, rng_.state().data(), 4);
    w.add("rng.seed", {1}, &cfg_.seed, 1);
    const Index envs = static_cast<Index>(counts.size());
    w.add("rng.envs", {envs, 4}, env_states.data(), env_states.size());
    w.add("progress.episodes", {envs}, counts.data(), counts.size());
    w.write(path);
  }

  static std::vector<std::int64_t> shape64(const std::vector<Index>& s) { return {s.begin(), s.end()}; }
  static void add_norm(SafetensorsWriter& w, const std::string& name, const RunningMeanStd& n) {
    w.add(name + ".mean", {n.dim()}, n.mean().data(), n.dim());
    w.add(name + ".var", {n.dim()}, n.var().data(), n.dim());
    const double c = n.count();
    w.add(name + ".count", {1}, &c, 1);
  }
  static RunningMeanStd read_norm(const SafetensorsFile& f, const std::string& name, Index dim) {
    Eigen::VectorXd mean(dim), var(dim);
    double count = 0;
    f.read(name + ".mean", {dim}, mean.data(), dim);
    f.read(name + ".var", {dim}, var.data(), dim);
    f.read(name + ".count", {1}, &count, 1);
    RunningMeanStd n(dim);
    try {
      n.set(mean, var, count);
    } catch (const Error& e) {
      throw Error("'" + f.what() + "': " + name + ": " + e.what());
    }
    return n;
  }

  template <class In, class Out>
  void normalize_obs(const In& raw, Out& out) const {
    if (cfg_.normalize_obs) obs_norm_.normalize(raw, out, cfg_.obs_clip);
    else out = raw;
  }
  float denormalize_value(float v) const {
    if (!cfg_.normalize_value) return v;
    return static_cast<float>(v * std::sqrt(value_norm_.var()(0) + 1e-8) + value_norm_.mean()(0));
  }

  // Starts an episode in every environment; \p observe adds the first observations to the statistics
  // (not after loading a checkpoint, whose statistics are restored as saved).
  void reset_all(bool observe = true) {
    for (Index e = 0; e < E_; ++e) start_episode(e);
    if (cfg_.normalize_obs && observe) update_global(obs_norm_, raw_, *comm_);
    normalize_obs(raw_, cur_);
  }
  void start_episode(Index e) {
    const Eigen::VectorXf o =
        envs_[e].reset(derive_seed(cfg_.seed, (static_cast<std::uint64_t>(offset_ + e) << 32) ^ ep_count_[e]++));
    check_obs(o, e, "reset");
    raw_.col(e) = o;
    ep_return_[e] = 0, ep_length_[e] = 0, disc_ret_[e] = 0;
  }
  void check_obs(const Eigen::VectorXf& o, Index e, const char* where) const {
    if (o.size() != model_.obs_dim())
      throw Error("PPO: environment " + std::to_string(e) + rank_suffix() + " " + where + "() returned " +
                  std::to_string(o.size()) + " observations, expected " + std::to_string(model_.obs_dim()));
    if (!o.allFinite())
      throw Error("PPO: environment " + std::to_string(e) + rank_suffix() + " " + where + "() returned a non-finite observation");
  }

  // Policy and value of the current observations cur_ (columns 0..E−1), in shards over the pool.
  template <class F>
  void infer(const Mat& x, Index n, F&& per_column) {
    const Index cap = cfg_.shard_size;
    const Index shards = (n + cap - 1) / cap;
    pool_.run(shards, [&](std::int64_t s, int w) {
      const Index b = s * cap, len = std::min(cap, n - b);
      auto& work = work_[w];
      model_.forward(work, x.middleCols(b, len));
      for (Index j = 0; j < len; ++j) per_column(b + j, work, j);
    });
  }

  /// Episode statistics gathered while collecting.
  struct EpisodeSums {
    double ret = 0, len = 0;
    std::int64_t episodes = 0;
  };

  /// Rolls every environment out for one horizon (the rollout buffers), then bootstraps V(s') of
  /// every step (next_value_).
  void collect(UpdateStats& st) {
    EpisodeSums sums;
    std::vector<Index> truncated;
    const Eigen::VectorXf raw_log_std = model_.log_std();  // fixed while collecting
    for (Index t = 0; t < cfg_.horizon; ++t) {
      const Index k0 = t * E_;
      act(k0, raw_log_std);
      step_envs(k0);
      if (cfg_.scale_rewards) scale_rewards(k0);
      end_episodes(k0, sums, truncated);
      bootstrap_truncated(k0, truncated);
      if (cfg_.normalize_obs) update_global(obs_norm_, raw_, *comm_);
      normalize_obs(raw_, cur_);
    }
    bootstrap_next_values();
    double s[3] = {sums.ret, sums.len, static_cast<double>(sums.episodes)};
    comm_->allreduce_sum(s, 3);
    st.episodes = static_cast<std::int64_t>(s[2]);
    st.mean_return = st.episodes ? s[0] / s[2] : std::nan("");
    st.mean_length = st.episodes ? s[1] / s[2] : std::nan("");
  }

  /// Samples every environment's action at the current observations; stores a, log π(a), V (step k0).
  void act(Index k0, const Eigen::VectorXf& raw_log_std) {
    const auto& dist = model_.distribution();
    obs_.middleCols(k0, E_) = cur_;
    infer(cur_, E_, [&](Index e, typename ActorCritic<float>::Work& w, Index j) {
      auto mean = model_.mean(w, j + 1).col(j);
      auto a = step_act_.col(e);
      dist.sample(mean, raw_log_std, env_rng_[e], a);
      act_.col(k0 + e) = a;
      Eigen::Matrix<float, 1, 1> lp;
      dist.log_prob(mean, raw_log_std, a, lp);
      logp_(k0 + e) = lp(0);
      val_(k0 + e) = denormalize_value(model_.value(w, j + 1)(0, j));
    });
  }

  /// Steps every environment with its action (in parallel); stores reward, ends and raw observations.
  void step_envs(Index k0) {
    pool_.run(E_, [&](std::int64_t e, int) {
      StepResult r = envs_[e].step(step_act_.col(e));
      check_obs(r.observation, e, "step");
      if (!std::isfinite(r.reward)) throw Error("PPO: environment " + std::to_string(e) + rank_suffix() + " returned a non-finite reward");
      const Index k = k0 + e;
      term_[k] = r.terminated, trunc_[k] = r.truncated && !r.terminated;
      rew_(k) = r.reward;
      ep_return_[e] += r.reward, ep_length_[e] += 1;
      raw_.col(e) = r.observation;
      if (r.terminated || r.truncated) final_raw_.col(e) = r.observation;
    });
    steps_ += E_global_;
  }

  /// Divides step k0's rewards by the running standard deviation of the discounted return.
  void scale_rewards(Index k0) {
    Eigen::Matrix<double, 1, Eigen::Dynamic> rets(1, E_);
    for (Index e = 0; e < E_; ++e) rets(e) = disc_ret_[e] = disc_ret_[e] * cfg_.gamma + rew_(k0 + e);
    update_global(ret_norm_, rets, *comm_);
    const float scale = static_cast<float>(1.0 / std::sqrt(ret_norm_.var()(0) + 1e-8));
    rew_.segment(k0, E_) *= scale;
  }

  /// Counts and restarts the episodes that ended at step k0; \p truncated gets the truncated ones.
  void end_episodes(Index k0, EpisodeSums& sums, std::vector<Index>& truncated) {
    truncated.clear();
    for (Index e = 0; e < E_; ++e) {
      const Index k = k0 + e;
      if (term_[k] || trunc_[k]) {
        sums.ret += ep_return_[e], sums.len += ep_length_[e], ++sums.episodes;
        if (trunc_[k]) truncated.push_back(e);
        start_episode(e);
      }
    }
  }

  /// V of the final observations of episodes truncated at step k0 (normalised with current statistics).
  void bootstrap_truncated(Index k0, const std::vector<Index>& truncated) {
    if (truncated.empty()) return;
    Mat fx(model_.obs_dim(), static_cast<Index>(truncated.size()));
    for (std::size_t i = 0; i < truncated.size(); ++i) {
      auto col = fx.col(static_cast<Index>(i));
      auto src = final_raw_.col(truncated[i]);
      if (cfg_.normalize_obs) obs_norm_.normalize(src, col, cfg_.obs_clip);
      else col = src;
    }
    infer(fx, fx.cols(), [&](Index i, typename ActorCritic<float>::Work& w, Index j) {
      next_value_(k0 + truncated[i]) = denormalize_value(model_.value(w, j + 1)(0, j));
    });
  }

  /// V of the state after every step that did not end its episode: the next step's value, and for
  /// the last step the value of the current observations; 0 after a termination.
  void bootstrap_next_values() {
    const Index T = cfg_.horizon;
    for (Index t = 0; t + 1 < T; ++t)
      for (Index e = 0; e < E_; ++e) {
        const Index k = t * E_ + e;
        if (!term_[k] && !trunc_[k]) next_value_(k) = val_(k + E_);
      }
    infer(cur_, E_, [&](Index e, typename ActorCritic<float>::Work& w, Index j) {
      const Index k = (T - 1) * E_ + e;
      if (!term_[k] && !trunc_[k]) next_value_(k) = denormalize_value(model_.value(w, j + 1)(0, j));
    });
    for (Index e = 0; e < E_; ++e)
      if (term_[(T - 1) * E_ + e]) next_value_((T - 1) * E_ + e) = 0;
    for (Index k = 0; k < E_ * T; ++k)
      if (term_[k]) next_value_(k) = 0;
  }

  void advantages(UpdateStats& st) {
    const Index N = E_ * cfg_.horizon;
    gae(rew_.data(), val_.data(), next_value_.data(), term_.data(), trunc_.data(), cfg_.horizon, E_,
        static_cast<float>(cfg_.gamma), static_cast<float>(cfg_.lambda), adv_.data(), ret_.data());
    if (comm_->size() == 1) {
      st.explained_variance = explained_variance(val_.data(), ret_.data(), N);
    } else {  // 1 − Var[R − V]/Var[R] over all ranks' samples
      const Vec resid = ret_ - val_;
      const Eigen::Vector3d r = global_mean_sd(ret_.data(), N, *comm_), d = global_mean_sd(resid.data(), N, *comm_);
      st.explained_variance = r(1) > 0 ? 1.0 - (d(1) * d(1)) / (r(1) * r(1)) : 0.0;
    }
    if (cfg_.normalize_value) {
      update_global(value_norm_, ret_.transpose(), *comm_);
      const double mu = value_norm_.mean()(0), sd = std::sqrt(value_norm_.var()(0) + 1e-8);
      return_scaled_ = ((ret_.cast<double>().array() - mu) / sd).cast<float>();
      value_scaled_ = ((val_.cast<double>().array() - mu) / sd).cast<float>();
    } else {
      return_scaled_ = ret_, value_scaled_ = val_;
    }
  }

  /// Epochs × minibatches of the clipped PPO loss, one Adam step per minibatch.
  void learn(UpdateStats& st) {
    const Index N = E_ * cfg_.horizon;
    const Index M = std::min(cfg_.minibatch_size, N);
    std::iota(perm_.begin(), perm_.end(), Index(0));
    LossStats total;
    double grad_norm_sum = 0;
    int minibatches = 0;
    for (int epoch = 0; epoch < cfg_.epochs; ++epoch) {
      for (Index i = N - 1; i > 0; --i) std::swap(perm_[i], perm_[rng_.below(static_cast<std::uint64_t>(i) + 1)]);
      for (Index b0 = 0; b0 < N; b0 += M) {
        const Index m = std::min(M, N - b0);
        const Index denom = gather_minibatch(b0, m);
        const Eigen::VectorXf raw_log_std = model_.log_std();
        const LossStats mbst = minibatch_gradient(m, denom, raw_log_std);
        grad_norm_sum += apply_gradient(mbst, raw_log_std);
        total += mbst;
        ++minibatches;
      }
    }
    const double inv = minibatches ? 1.0 / minibatches : 0.0;
    st.policy_loss = total.policy_loss * inv, st.value_loss = total.value_loss * inv;
    st.bounds_loss = total.bounds_loss * inv, st.approx_kl = total.approx_kl * inv;
    st.clip_fraction = total.clip_fraction * inv, st.grad_norm = grad_norm_sum * inv;
    st.entropy = model_.distribution().entropy(model_.log_std());
  }

  /// Copies the \p m samples perm_[b0…] into the minibatch buffers and normalises their advantages
  /// over the minibatches of all ranks; returns the loss divisor (the global minibatch size).
  Index gather_minibatch(Index b0, Index m) {
    for (Index j = 0; j < m; ++j) {
      const Index k = perm_[b0 + j];
      mb_obs_.col(j) = obs_.col(k);
      mb_act_.col(j) = act_.col(k);
      mb_scalars_(0, j) = adv_(k), mb_scalars_(1, j) = return_scaled_(k), mb_scalars_(2, j) = value_scaled_(k), mb_scalars_(3, j) = logp_(k);
    }
    const Eigen::Vector3d adv = global_mean_sd(mb_scalars_.row(0).data(), m, *comm_);
    const Index denom = static_cast<Index>(adv(2));
    if (cfg_.normalize_advantage && denom > 1)
      mb_scalars_.row(0).head(m) = ((mb_scalars_.row(0).head(m).cast<double>().array() - adv(0)) / (adv(1) + 1e-8)).cast<float>();
    return denom;
  }

  /// Loss gradient of the gathered minibatch of \p m samples, summed over the thread shards (and over
  /// the ranks) into grad_; returns the minibatch's loss statistics.
  LossStats minibatch_gradient(Index m, Index denom, const Eigen::VectorXf& raw_log_std) {
    const Index A = model_.act_dim(), cap = cfg_.shard_size;
    const auto& dist = model_.distribution();
    const Index shards = (m + cap - 1) / cap;
    pool_.run(shards, [&](std::int64_t s, int w) {
      const Index b = s * cap, len = std::min(cap, m - b);
      auto& work = work_[w];
      auto x = mb_obs_.middleCols(b, len);
      model_.forward(work, x);
      shard_grad_[s].setZero();
      shard_dlog_[s].setZero();
      const float* advs = mb_scalars_.row(0).data() + b;
      const float* ret = mb_scalars_.row(1).data() + b;
      const float* old_v = mb_scalars_.row(2).data() + b;
      const float* old_lp = mb_scalars_.row(3).data() + b;
      shard_stats_[s] = ppo_loss(dist, cfg_.loss, model_.mean(work, len), raw_log_std, model_.value(work, len), mb_act_.middleCols(b, len),
                                 old_lp, advs, ret, old_v, denom, model_.dmean(work, len), model_.dvalue(work, len), shard_dlog_[s],
                                 shard_work_[s].leftCols(len));
      model_.backward(work, x, shard_grad_[s].data());
    });
    grad_.setZero();
    LossStats mbst;
    for (Index s = 0; s < shards; ++s) {
      grad_ += shard_grad_[s];
      grad_.tail(A) += shard_dlog_[s];
      mbst += shard_stats_[s];
    }
    if (comm_->size() > 1) {  // sum of every rank's share of the global minibatch mean
      comm_->allreduce_sum(grad_.data(), static_cast<std::size_t>(grad_.size()));
      double l[5] = {mbst.policy_loss, mbst.value_loss, mbst.bounds_loss, mbst.approx_kl, mbst.clip_fraction};
      comm_->allreduce_sum(l, 5);
      mbst.policy_loss = l[0], mbst.value_loss = l[1], mbst.bounds_loss = l[2], mbst.approx_kl = l[3], mbst.clip_fraction = l[4];
    }
    return mbst;
  }

  /// The entropy bonus's gradient, norm clipping, one Adam step and the KL schedule; returns the
  /// gradient norm before clipping.
  double apply_gradient(const LossStats& mbst, const Eigen::VectorXf& raw_log_std) {
    const Index A = model_.act_dim();
    for (Index i = 0; i < A; ++i)
      if (model_.distribution().passes(raw_log_std(i))) grad_(model_.log_std_offset() + i) -= static_cast<float>(cfg_.loss.entropy_coef);
    if (actor_frozen_) grad_.head(model_.critic_offset()).setZero(), grad_.tail(A).setZero();
    const double norm = clip_grad_norm(grad_, cfg_.max_grad_norm);
    if (actor_frozen_) {  // Adam's moments must not move the held parameters either
      frozen_.head(model_.critic_offset()) = model_.params().head(model_.critic_offset());
      frozen_.tail(A) = model_.params().tail(A);
    }
    adam_.step(model_.params(), grad_, sched_.lr);
    if (actor_frozen_) {
      model_.params().head(model_.critic_offset()) = frozen_.head(model_.critic_offset());
      model_.params().tail(A) = frozen_.tail(A);
    }
    if (!actor_frozen_) sched_.on_minibatch(mbst.approx_kl);  // a held actor's KL of 0 must not raise the rate
    return norm;
  }

  std::vector<Env> envs_;
  ActorCritic<float> model_;
  PPOConfig cfg_;
  ThreadPool pool_;
  Rng rng_;
  std::shared_ptr<Collective> comm_;
  Index E_ = 0, E_global_ = 0, offset_ = 0;
  std::vector<Index> env_counts_;
  Adam<float> adam_;
  LrScheduler sched_;
  RunningMeanStd obs_norm_, value_norm_, ret_norm_;
  std::vector<typename ActorCritic<float>::Work> work_;
  std::vector<Rng> env_rng_;
  Mat obs_, act_, raw_, cur_, final_raw_, step_act_, mb_obs_, mb_act_;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> mb_scalars_;  // rows: adv, ret, old value, old log π
  Vec logp_, val_, rew_, adv_, ret_, grad_;
  Vec next_value_;                     // V(s′) of every step (0 after a termination)
  Vec value_scaled_, return_scaled_;   // values and returns in the value head's (normalised) scale
  std::vector<std::uint8_t> term_, trunc_;
  std::vector<double> ep_return_, disc_ret_;
  std::vector<std::int64_t> ep_length_, ep_count_;
  std::vector<Index> perm_;
  std::vector<Vec> shard_grad_, shard_dlog_;
  std::vector<LossStats> shard_stats_;
  std::vector<Eigen::Matrix<float, 1, Eigen::Dynamic>> shard_work_;
  std::int64_t steps_ = 0, updates_ = 0;
  bool actor_frozen_ = false;
  Vec frozen_;  // the held actor parameters during an Adam step (set_actor_frozen)
};

}  // namespace ppo
