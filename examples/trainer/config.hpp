/// \file
/// The trainer's configuration (JSON, every field optional with the documented default), the
/// actor/critic networks it builds, and the deployment of a trained policy on problems — shared by
/// the trainer, fabrics-eval --policy and the tests.
///
/// The functions are compiled once, in config.cpp (CMake target trainer_core, with FabricEnv in
/// fabric_env.cpp): a file that includes this header parses neither nlohmann/json's parser nor
/// the networks' and the environment's bodies.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <ppo/nn.hpp>
#include <ppo/policy.hpp>

#include "demonstrations.hpp"
#include "fabric_env.hpp"

namespace ppo {
template <class S>
class ActorCritic;
}  // namespace ppo

namespace trainer {

/// Network family (ablation "MLP vs 3D-CNN").
enum class NetworkKind {
  kCnn,  ///< Thesis Table 3.4: 3D-CNN heads for BPS and exploration map + proprioception FC, trunk 512-256-128.
  kMlp   ///< One MLP over the whole observation (hidden sizes TrainerConfig::mlp_hidden).
};

/// Everything a training run is made of. JSON keys are the field names; see config_from_json().
struct TrainerConfig {
  std::string robot = "panda";        ///< A bundled robot (fabrics::robot_registry(): "panda", "ur5e").
  int envs = 16;                      ///< Parallel environments.
  int threads = 2;                    ///< Worker threads (rollouts and gradient shards).
  std::int64_t total_steps = 200000;  ///< Policy steps over all environments.
  std::uint64_t seed = 1;             ///< Seed of everything: networks, actions, episode picks, problem pools.
  NetworkKind network = NetworkKind::kMlp;  ///< Default MLP: ≈ 20× cheaper per sample than the CNN on a CPU.
  std::vector<Eigen::Index> mlp_hidden{256, 128};  ///< Hidden sizes of the MLP (ELU).
  ppo::PPOConfig ppo{};               ///< PPO hyper-parameters (library defaults; horizon etc. below override).
  EnvConfig env{};                    ///< The environment.
  /// Scene mix of the training pool: family → weight (families of fabrics::scene_families() and
  /// "dataset" for the problem files in `dataset`). Thesis Table 3.1: 55 % dataset, 15 % each of
  /// forest, shelves and flying cuboids.
  std::map<std::string, double> mix{{"forest", 1.0}, {"shelves", 1.0}, {"flying", 1.0}};
  std::vector<std::string> dataset;   ///< Problem-set files (e.g. MotionBenchMaker imports) for "dataset".
  int pool_size = 1000;               ///< Problems drawn up front for training.
  /// Held-out problem-set files evaluated (concatenated, in order) every eval_every updates (none:
  /// no evaluation). JSON: one file name or an array of them.
  std::vector<std::string> eval_problems;
  int eval_limit = 100;               ///< Problems of it used per evaluation.
  int eval_every = 20;                ///< Updates between evaluations (0: only at the end).
  int checkpoint_every = 10;          ///< Updates between checkpoints.
  bool curriculum = true;             ///< Two-stage curriculum (stage 1: intrinsic only, switch off).
  /// Mean unique exploration cells per episode that ends stage 1 (the thesis gives no value: "a
  /// certain threshold"). An untrained policy already visits about 30 cells of a 10³ map per
  /// 40-step episode (the wall demonstration's first updates), so 12 ends stage 1 almost at once;
  /// set it with curriculum_max_steps per task (the demonstration: 45 on its 10³ map, cap 400k steps).
  double curriculum_threshold = 12.0;
  /// Stage 2 starts after this many policy steps at the latest (≤ 0: only the threshold decides).
  std::int64_t curriculum_max_steps = 0;
  /// Switch output at the start of the task (0: off, the networks' own initialisation). When
  /// nonzero, the actor's switch output is reset to this constant (its weights 0, its bias this)
  /// when the networks are initialised and again when curriculum stage 2 begins. Above
  /// EnvConfig::switch_threshold, the deterministic policy then switches at its first step and so
  /// reproduces pure fabrics exactly; training learns where a detour first pays (issue 24: "never
  /// worse than the fabric it steers"). Stage 1's hand motion, learned with the switch held off,
  /// is kept for the episodes in which the policy delays the switch.
  double switch_bias = 0.0;
  /// Warm start (JSON object "demonstrations"): with demos.problems > 0 the policy is first cloned
  /// from planner demonstrations of the training pool (demonstrations.hpp; ppo::PPO::clone with
  /// `clone`), written as policy_clone.safetensors (with DAgger rounds, each round's clone before the
  /// last also as policy_clone_roundK.safetensors) and evaluated; PPO then fine-tunes it in
  /// curriculum stage 2 (the demonstrations replace stage 1's exploration). JSON keys: problems,
  /// planning_time, lookahead, plan_direct, plans, plan_to_pose, fallback_plans, stuck_speed, stuck_time, dagger_rounds, seed
  /// (DemoConfig), file (demo_file), extends (demo_extends), epochs, minibatch_size, lr, log_std, validation_fraction,
  /// weight_decay, input_noise (`clone`) and critic_warmup_updates.
  DemoConfig demos{};
  ppo::CloneConfig clone{};  ///< Behaviour cloning's options.
  /// PPO updates after cloning that train the critic alone (ppo::PPO::set_actor_frozen), so the
  /// fine-tune's first policy gradients have a value baseline of the cloned policy (JSON
  /// "demonstrations.critic_warmup_updates").
  int critic_warmup_updates = 0;
  /// Demonstrations file: read when it exists (its sizes must match), else written after the
  /// demonstrations are made (empty: not kept). A data-parallel run needs one made beforehand.
  std::string demo_file;
  /// A smaller demonstrations file to extend (JSON "demonstrations.extends"): when demo_file does
  /// not exist and this one does, it must hold the first K < demos.problems problems of the same
  /// pool under the same other settings; its samples are kept and only problems K… are
  /// demonstrated (a 24,000-problem set from a 12,000-problem one in half the time). Empty or
  /// missing: every problem is demonstrated.
  std::string demo_extends;
};

/// Makes \p ac's switch output (the last action's mean) the constant \p bias: its row of the
/// actor's output layer (the actor's last two tensors, a weight with one row per action and its
/// bias) becomes 0 and its bias \p bias. \throws Error when the actor ends in no such layer.
void reset_switch_output(ppo::ActorCritic<float>& ac, double bias);

/// Reads an EnvConfig from \p j over the defaults of \p c. \throws Error naming an unknown or mistyped field.
void env_from_json(const nlohmann::json& j, EnvConfig& c);
/// The JSON of \p c (all fields; env_from_json reads it back to the same configuration).
nlohmann::json env_to_json(const EnvConfig& c);
/// Reads a TrainerConfig from JSON text \p text (\p source names it in errors).
/// \throws Error naming the source and the field at fault.
TrainerConfig config_from_json(const std::string& text, const std::string& source);
/// Reads a config file (see config_from_json). \throws Error naming the file.
TrainerConfig load_config(const std::string& path);

/// Widths of the observation's blocks for observation width \p obs_dim under \p c.
ppo::ThesisInputs thesis_inputs(const EnvConfig& c, Eigen::Index obs_dim);
/// The actor network (outputs the action mean) for observation width \p obs_dim.
std::unique_ptr<ppo::Layer<float>> make_actor(NetworkKind kind, const std::vector<Eigen::Index>& hidden, const EnvConfig& c,
                                              Eigen::Index obs_dim, Eigen::Index act_dim);
/// The critic network (outputs the value).
std::unique_ptr<ppo::Layer<float>> make_critic(NetworkKind kind, const std::vector<Eigen::Index>& hidden, const EnvConfig& c,
                                               Eigen::Index obs_dim);

/// What fabrics-eval needs beside a policy export to rebuild its environment: written by the trainer
/// as `<policy>.json`.
struct PolicyInfo {
  std::string robot;                  ///< Robot name.
  NetworkKind network = NetworkKind::kMlp;  ///< Network family.
  std::vector<Eigen::Index> mlp_hidden;  ///< MLP hidden sizes.
  EnvConfig env;                      ///< The environment's configuration.
  /// An ensemble (the file's optional "ensemble": other exports of the same network, paths relative
  /// to the description's folder): their deterministic actions are averaged with the policy's own
  /// (ppo::Policy's ensemble). Resolved paths on load; empty: the policy alone.
  std::vector<std::string> ensemble;
};

/// Writes \p info to \p path atomically.
void save_policy_info(const std::string& path, const PolicyInfo& info);
/// Reads `<policy>.json`; the environment's keypoint box is the robot's (KeypointBox::for_robot, as the
/// trainer sets it; the file does not hold it). \throws Error naming the file and field.
PolicyInfo load_policy_info(const std::string& path);

/// The policy \p policy_path describes (\p info, from `<policy>.json`) ready to act in environments of
/// \p obs_dim / \p act_dim: the export alone, or with info.ensemble's members averaged in.
/// \throws Error naming the file at fault.
std::unique_ptr<ppo::Policy> load_policy(const PolicyInfo& info, const std::string& policy_path, Eigen::Index obs_dim, Eigen::Index act_dim);

/// Rolls \p policy out on \p problem in \p env: one deterministic action per policy step until the
/// episode ends (collision or time). reaction_time of the result is the median wall time of one
/// policy inference plus the BPS update (the fabric's own step time is fabrics-eval's figure).
template <int N>
fabrics::ProblemResult rollout_policy(FabricEnv<N>& env, ppo::Policy& policy, const fabrics::Problem& problem,
                                      fabrics::Recording* rec = nullptr);

/// Rolls the exported policy \p policy_path (with its description \p info) out on the first \p limit
/// problems of \p problems (all if negative) over \p jobs threads, each with its own environment and
/// policy copy. Results are in problem order and do not depend on \p jobs. With \p recordings, each
/// rollout's motion is recorded there (resized to the problem count).
template <int N>
std::vector<fabrics::ProblemResult> evaluate_policy(std::shared_ptr<const fabrics::RobotModel<N>> model, const PolicyInfo& info,
                                                    const std::string& policy_path, const std::vector<fabrics::Problem>& problems,
                                                    int limit, int jobs, std::vector<fabrics::Recording>* recordings = nullptr);

// Compiled in config.cpp for the bundled robots' DOFs.
extern template fabrics::ProblemResult rollout_policy<6>(FabricEnv<6>&, ppo::Policy&, const fabrics::Problem&, fabrics::Recording*);
extern template fabrics::ProblemResult rollout_policy<7>(FabricEnv<7>&, ppo::Policy&, const fabrics::Problem&, fabrics::Recording*);
extern template std::vector<fabrics::ProblemResult> evaluate_policy<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const PolicyInfo&,
                                                                       const std::string&, const std::vector<fabrics::Problem>&, int, int,
                                                                       std::vector<fabrics::Recording>*);
extern template std::vector<fabrics::ProblemResult> evaluate_policy<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const PolicyInfo&,
                                                                       const std::string&, const std::vector<fabrics::Problem>&, int, int,
                                                                       std::vector<fabrics::Recording>*);

}  // namespace trainer
