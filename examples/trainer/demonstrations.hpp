/// \file
/// Demonstrations for a warm start of the policy (issue 24's route: behaviour cloning from planner
/// paths, then PPO). The expert acts in FabricEnv's own action space, so the policy can imitate it:
///
/// - where pure fabrics reaches the goal from the start, the expert switches at its first step
///   (one sample: the switch +1; the other actions weigh 0, the fabric ignores them);
/// - where it does not, RRT-Connect plans a path (fabrics::plan_joint_path, the evaluator's own
///   collision model) and every policy step sets a carrot `lookahead` rad of path ahead of the arm
///   (fabrics::PathFollower): the joint target is the carrot (a posture pull with
///   EnvConfig::joint_posture_gain), the hand moves toward the carrot's hand pose (clipped to the
///   action's ±1), the switch stays −1 until the carrot reaches the path's end, then +1 (the fabric
///   finishes with its goal approach). Only rollouts that reach the goal without a contact are kept.
///
/// With EnvConfig::takeover (pure fabrics drives first) the expert is "fabric first, plan where it
/// stalls": pure fabrics is rolled out; where it reaches the goal every policy step's state is a
/// "keep the fabric" sample (the switch +1, the other actions weigh 0); where it does not, the states
/// before it stalls (DemoConfig::stuck_speed, stuck_time) are such samples, and from the stalled
/// state RRT-Connect plans and the carrot rollout above follows (switch −1), handing back at the
/// path's end. The switch's labels then depend on what the arm's state shows (its speed, the hand's
/// error, the time), not on whether a scene's direct route is free.
///
/// The result is what ppo::PPO::clone fits: raw observations, actions in [−1, 1] and per-action
/// weights. Needs the planner (fabrics_planner, built where OMPL is found).
#pragma once

#include <Eigen/Core>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <fabrics/sim/problem_set.hpp>
#include <ppo/nn.hpp>

#include "fabric_env.hpp"

namespace trainer {

/// How demonstrations are made (the trainer config's "demonstrations" object).
struct DemoConfig {
  int problems = 0;            ///< Training-pool problems demonstrated, the pool's first ones (0: no warm start).
  double planning_time = 0.5;  ///< RRT-Connect's budget per problem (s).
  double lookahead = 0.6;      ///< Carrot distance along the path at each policy step (rad).
  /// Plan also the problems pure fabrics solves: their planned rollouts train the hand and joint
  /// actions (the switch weighs 0 in them), beside their one "switch now" sample, so the detours
  /// are learned from every problem while the switch is learned from where pure fabrics fails.
  bool plan_direct = false;
  /// RRT-Connect plans per planned problem; the shortest (joint-space length) is followed. Its routes
  /// are random, so one scene's plans go round an obstacle either way; the shortest of several is a
  /// more consistent choice for a policy to imitate. 1: the first plan.
  int plans = 1;
  /// Plan to the goal pose rather than to the problem's goal configuration
  /// (fabrics::PlannerOptions::plan_to_pose): the plan ends at any collision-free IK solution of
  /// the hand's goal pose, which the fabric's goal approach then finishes.
  bool plan_to_pose = false;
  /// With EnvConfig::takeover: every plan of the `plans` tries is kept, and where the shortest's
  /// rollout fails (a contact, or the goal not reached in the episode), the next shortest is followed
  /// from the same stalled state, and so on; false: the shortest alone. More of the problems pure
  /// fabrics fails are demonstrated, at the cost of the extra rollouts.
  bool fallback_plans = false;
  /// With EnvConfig::takeover, the expert lets pure fabrics drive and takes over where it stalls:
  /// at the first policy step after the start at which the hand is not yet within the keypoint
  /// threshold and the fabric's joint speed ‖q̇‖ is below this (rad/s), or the episode has run
  /// stuck_time; it plans from there and follows the plan (the carrot, as above), then hands back.
  double stuck_speed = 0.1;
  /// The latest takeover (s into the episode; see stuck_speed): a fabric still crawling then is taken over.
  double stuck_time = 6.0;
  std::uint64_t seed = 1;      ///< OMPL's seed (plans stay time-limited, so repeatable only up to timing).
  /// DAgger rounds after the first cloning (Ross et al. 2011): the cloned policy drives the arm on
  /// the demonstrated problems, the expert labels the states it visits (its plan's carrot from
  /// where the arm is, or "switch now" on a problem pure fabrics solves), the samples join the
  /// demonstrations and the policy is cloned again. Corrects the drift of a policy that only saw
  /// the expert's own states. With EnvConfig::takeover the states from the policy's first
  /// takeover on are labelled (see relabel).
  int dagger_rounds = 0;
};

/// The demonstrations of a set of problems.
struct Demonstrations {
  Eigen::MatrixXf obs;      ///< Raw observations (obs_dim × n).
  Eigen::MatrixXf actions;  ///< Expert actions (act_dim × n), in [−1, 1].
  Eigen::MatrixXf weights;  ///< Per-action weights (act_dim × n): 1, or 0 where the action is ignored.
  int problems = 0;         ///< Problems tried.
  int direct = 0;           ///< Of them, solved by pure fabrics (one "switch now" sample each; with takeover, a "keep" sample per policy step).
  int planned = 0;          ///< Planned (pure fabrics failed, or plan_direct).
  int plan_failures = 0;    ///< Plans not found in time.
  int kept = 0;             ///< Planned rollouts that reached the goal without contact (their samples kept).
  double seconds = 0;       ///< Wall time.
  std::string settings;     ///< demo_settings() of the configuration that made them.
  /// Per problem demonstrated: 0 no sample (no plan, or the planned rollout failed), 1 direct
  /// (pure fabrics solves it; with plan_direct its kept plan may be in paths), 2 planned and kept.
  std::vector<std::int64_t> kinds;
  /// Per problem: the kept plan's waypoints (N values each, flattened; empty when none was kept).
  std::vector<std::vector<double>> paths;

  /// Appends \p o's samples (the counts and per-problem records stay this one's).
  void append_samples(const Demonstrations& o);
  /// Appends \p o, the demonstrations of the problems after this one's: its samples, counts,
  /// per-problem records and time (the settings stay this one's; the caller sets them).
  void extend(const Demonstrations& o);
};

/// Demonstrates the first \p config.problems problems of \p pool in environments of \p env_config
/// (stage 2) over \p threads threads. Samples are in problem order and do not depend on the thread
/// count (the plans do depend on the machine's timing). The expert's roll-outs leave
/// EnvConfig::stall_speed off: it watches pure fabrics as it is, stalls included. \throws Error when the planner is not built
/// in or the environment has no joint-space action.
template <int N>
Demonstrations demonstrate(std::shared_ptr<const fabrics::RobotModel<N>> model, const EnvConfig& env_config,
                           const std::vector<fabrics::Problem>& pool, const DemoConfig& config, int threads);

/// One DAgger round (DemoConfig::dagger_rounds): rolls the exported policy \p policy_path
/// (networks \p network, \p hidden) out on the problems \p first demonstrated and returns the
/// expert's labels of the states it visits, up to the policy's switch: a kept plan's carrot
/// action from the arm's configuration (PathFollower), or "switch now" on a direct problem.
/// With EnvConfig::takeover the roll-out runs to the episode's end and the states from the
/// policy's first takeover on are labelled (those before are pure fabrics' own, labelled
/// already): "hand back" (the switch +1 alone) on a problem pure fabrics solves; on a planned
/// one the stored plan's carrot (the switch −1) until the path's end, then "hand back".
/// The policy drives as deployed, EnvConfig::stall_speed's takeovers included (each counts as
/// its takeover). Deterministic (the policy's mean, the stored plans) and independent of \p threads.
template <int N>
Demonstrations relabel(std::shared_ptr<const fabrics::RobotModel<N>> model, const EnvConfig& env_config,
                       const std::vector<fabrics::Problem>& pool, const Demonstrations& first, const DemoConfig& config,
                       const std::string& policy_path, const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>& actor,
                       int threads);

/// The settings a demonstrations file was made with, as its metadata records them ("problems=…;
/// planning_time=…;lookahead=…;plan_direct=…", then ";plans=…", ";plan_to_pose=2", ";fallback_plans=1" and the takeover expert's
/// ";takeover=1;stuck_speed=…;stuck_time=…" where they apply): a cached file is used only for the same ones.
std::string demo_settings(const DemoConfig& c, const EnvConfig& env);

/// Writes \p d as safetensors (tensors obs, actions, weights; counts in the metadata), atomically.
void save_demonstrations(const std::string& path, const Demonstrations& d);
/// Reads a file of save_demonstrations. \throws Error naming the file and the tensor at fault.
Demonstrations load_demonstrations(const std::string& path);

extern template Demonstrations demonstrate<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const EnvConfig&,
                                              const std::vector<fabrics::Problem>&, const DemoConfig&, int);
extern template Demonstrations relabel<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                          const Demonstrations&, const DemoConfig&, const std::string&,
                                          const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>&, int);
extern template Demonstrations relabel<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                          const Demonstrations&, const DemoConfig&, const std::string&,
                                          const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>&, int);
extern template Demonstrations demonstrate<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const EnvConfig&,
                                              const std::vector<fabrics::Problem>&, const DemoConfig&, int);

}  // namespace trainer
