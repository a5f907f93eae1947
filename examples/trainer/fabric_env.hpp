/// \file
/// The environment of geometric-fabrics-guided RL (thesis section 3.4) on FabricController and,
/// optionally, the simulator: observations (Table 3.2), actions (Table 3.3), rewards (Table 3.5),
/// the two-stage curriculum's switches, and the metrics of evaluation (DESIGN.md).
///
/// examples/trainer is the only place where fabrics and ppo meet (DESIGN.md layers); fabrics-eval
/// --policy includes this header to deploy a trained policy.
///
/// Frames: robot base frame, SI units. Time: the policy acts every 1/policy_rate s (2 Hz), the
/// fabric steps at control_rate (60 Hz), the simulator (when on) at its own rate (1 kHz).
#pragma once

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fabrics/controller.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/sim/evaluation.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/sim/scenes.hpp>
#include <fabrics/sim/simulator.hpp>
#include <fabrics/world/collision.hpp>
#include <ppo/algorithm.hpp>

namespace trainer {

using fabrics::Error;

/// An axis-aligned grid of R×R×R cell centres spanning [lo, hi] (the BPS points are its nodes;
/// the exploration map its cells).
struct Grid {
  Eigen::Vector3d lo{-0.75, -1.0, -0.1};  ///< Minimum corner in the base frame (m) (thesis eq. 3.15).
  Eigen::Vector3d hi{1.5, 1.0, 1.25};     ///< Maximum corner (m) (thesis).
  int resolution = 16;                    ///< Points (or cells) per axis.

  /// Number of points.
  [[nodiscard]] int size() const { return resolution * resolution * resolution; }
  /// Flat index of (i, j, k) (x slowest, z fastest: the (D, H, W) order of ppo::Volume).
  [[nodiscard]] int index(int i, int j, int k) const { return (i * resolution + j) * resolution + k; }
  /// Node (i, j, k) of a point grid: lo at 0, hi at R−1.
  [[nodiscard]] Eigen::Vector3d node(int i, int j, int k) const {
    const double s = resolution > 1 ? 1.0 / (resolution - 1) : 0.0;
    return lo + (hi - lo).cwiseProduct(Eigen::Vector3d(i, j, k) * s);
  }
  /// Centre of cell (i, j, k) of a cell grid: R cells of equal size between lo and hi.
  [[nodiscard]] Eigen::Vector3d cell_center(int i, int j, int k) const {
    return lo + (hi - lo).cwiseProduct((Eigen::Vector3d(i, j, k).array() + 0.5).matrix() / resolution);
  }
  /// Cell containing \p p, or −1 outside the grid.
  [[nodiscard]] int cell_of(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d u = (p - lo).cwiseQuotient(hi - lo) * resolution;
    if (!(u.minCoeff() >= 0) || !(u.maxCoeff() < resolution)) return -1;
    return index(static_cast<int>(u.x()), static_cast<int>(u.y()), static_cast<int>(u.z()));
  }
};

/// Static basis point set (thesis eq. 3.16): for each grid node b_i the vector x̃_i − b_i to the
/// nearest obstacle surface point (the robot excluded), written channel-major (3, R, R, R) into
/// \p out. Inside an obstacle the vector points to its surface (the closest surface point). An
/// empty world gives zero vectors. Vectors longer than \p cap are scaled to length cap, so far
/// obstacles do not dominate the input statistics.
void basis_point_set(const fabrics::World& world, const Grid& g, double cap, float* out);

/// The exploration map (thesis 3.4.2) and its count-based intrinsic reward (eq. 3.17–3.18): visit
/// counts n of the cells of a grid, per episode.
class ExplorationMap {
 public:
  /// A map over the cells of \p grid; reward r = Σ_{cells} w e^{−decay (n − 1)}, w = 1/(d_goal + offset).
  ExplorationMap(const Grid& grid, double decay, double offset)
      : grid_(grid), decay_(decay), offset_(offset), counts_(static_cast<std::size_t>(grid.size()), 0) {}
  /// Clears every count (a new episode).
  void reset() {
    std::fill(counts_.begin(), counts_.end(), 0);
    unique_ = 0;
  }
  /// Counts one visit of each (distinct) cell of \p cells — the cells entered since the last policy
  /// step — and returns their reward for a goal at \p goal (m). Cells < 0 (outside) are ignored.
  double visit(const std::vector<int>& cells, const Eigen::Vector3d& goal) {
    double r = 0;
    const int R = grid_.resolution;
    for (int c : cells) {
      if (c < 0) continue;
      const int n = ++counts_[static_cast<std::size_t>(c)];
      if (n == 1) ++unique_;
      const int i = c / (R * R), j = (c / R) % R, k = c % R;
      r += std::exp(-decay_ * (n - 1)) / ((grid_.cell_center(i, j, k) - goal).norm() + offset_);
    }
    return r;
  }
  /// Marks \p cell visited without reward (the start cell of an episode).
  void mark(int cell) {
    if (cell >= 0 && counts_[static_cast<std::size_t>(cell)]++ == 0) ++unique_;
  }
  /// Visit count of cell \p c.
  [[nodiscard]] int count(int c) const { return counts_.at(static_cast<std::size_t>(c)); }
  /// Cells visited at least once.
  [[nodiscard]] int unique() const { return unique_; }
  /// Writes the binary map (1: visited) into \p out (grid.size() values, Grid::index order).
  void write(float* out) const {
    for (int n : counts_) *out++ = n > 0 ? 1.0f : 0.0f;
  }
  /// The grid.
  [[nodiscard]] const Grid& grid() const { return grid_; }

 private:
  Grid grid_;
  double decay_, offset_;
  std::vector<int> counts_;
  int unique_ = 0;
};

/// Everything an environment is built from; every default's source is on it (thesis Tables 3.2–3.5
/// where it gives one). Read from the trainer's JSON config with config_from_json().
struct EnvConfig {
  // --- timing (thesis 3.4) ---
  double policy_rate = 2.0;      ///< Policy steps per second (Hz) (thesis).
  double control_rate = 60.0;    ///< Fabric steps per second (Hz) (thesis).
  double episode_time = 20.0;    ///< Episode length (s) (thesis; DESIGN.md's time limit).
  bool dynamics = false;         ///< Simulator in the loop (torque tracking at 1 kHz); false: ideal tracking
                                 ///< (the robot is where the fabric integrates it), about 3× faster to train.
  // --- actions (Table 3.3) ---
  double translation_scale = 0.15;  ///< Relative EE translation per unit action (m); actions are clipped to ±1.
  double rotation_scale = 0.3;      ///< Relative EE rotation per unit action (rad).
  bool joint_action = true;         ///< Policy sets the joint-space target (ablation: off → the attractor keeps q_neutral).
  /// Before the switch, the joint-space target pulls as a posture (JointAttractor::set_posture) with
  /// this forcing gain, as the planner + fabric follower pulls toward its carrot
  /// (PostureParams::forcing_gain, 50); 0: the joint attractor's own gains (the thesis).
  double joint_posture_gain = 0.0;
  /// The switch turns on when its action exceeds this. 0 is the thesis's rounding of a [0, 1] output
  /// (here ±1 around 0); a higher value makes an untrained Gaussian policy switch later on average.
  double switch_threshold = 0.0;
  /// Stage 2: the switch turns on by itself once this fraction of the episode has passed (≥ 1: never,
  /// the thesis). A trained Gaussian policy may leave switching to its exploration noise; its
  /// deterministic mean then never switches, and a deadline leaves the fabric time to converge.
  double switch_deadline = 1.0;
  /// After the switch the fabric is pure fabrics' as fabrics-eval runs it (fabrics::evaluate_problem):
  /// the goal, the problem's goal.configuration for the goal approach (set_approach_configuration)
  /// and the joint attractor toward q_neutral at the fabric's own gains (FabricParams::joint). A
  /// policy that switches at its first step then *is* pure fabrics. false (the thesis): the goal
  /// alone, the joint attractor off.
  bool switch_to_pure_fabrics = false;
  /// Takeover (stage 2; needs switch_to_pure_fabrics): the episode starts with the switch on (pure
  /// fabrics drives) and the switch action decides at every policy step, both ways: above the
  /// threshold pure fabrics drives (set up afresh when it takes back over), at or below it the
  /// policy's hand and joint actions do. The policy then learns where the fabric stalls rather than
  /// whether a scene's direct route is free; a policy whose switch stays above the threshold is pure
  /// fabrics. false (the thesis): the policy drives first and the switch, once on, stays on.
  bool takeover = false;
  /// Takeover at a stall (with takeover; a value ≥ 0 turns it on): where pure fabrics drives and
  /// has stalled short of the goal — the hand not within success_threshold and the fabric's joint
  /// speed ‖q̇‖ below stall_speed (rad/s), the takeover expert's own test (DemoConfig::stuck_speed)
  /// — the policy's hand and joint actions drive the next policy step, whatever its switch says.
  /// Otherwise the switch decides as with takeover alone: it may take over earlier and hands back
  /// when it will; if the fabric then stalls again, the policy drives again. Not at the episode's
  /// first step nor after switch_deadline. The policy's switch then need not learn the expert's
  /// speed test, only what it cannot see (a fabric crawling toward a late success, or one that
  /// stalls for good). Negative: off.
  double stall_speed = -1.0;
  /// Takeover at a crawl (with stall_speed on; a value ≥ 0 turns it on): the fabric also counts as
  /// stalled where the hand's keypoint error (m, KeypointBox::error) has fallen by less than
  /// stall_progress over the last stall_window seconds of policy steps. It catches a fabric that is
  /// jostled about a local minimum (moving obstacles) above stall_speed; it also hands over one
  /// crawling toward a late success, so it is a choice per robot and scene mix, made on a
  /// validation split. Negative: off.
  double stall_progress = -1.0;
  double stall_window = 3.0;  ///< The window of stall_progress (s; a whole number of policy steps, at least one).
  // --- observations (Table 3.2) ---
  Grid bps{};                       ///< Static BPS grid (16³, thesis).
  double bps_cap = 1.0;             ///< Longest BPS vector / dynamic-BPS distance passed in (m).
  bool exploration_map = true;      ///< Exploration map in the observation (ablation: off).
  Grid explore{Eigen::Vector3d(-0.75, -1.0, -0.1), Eigen::Vector3d(1.5, 1.0, 1.25), 20};  ///< 20³ (thesis), the BPS box.
  // --- rewards (Table 3.5) ---
  double success_threshold = 0.08;  ///< Mean keypoint error of success (m) (thesis).
  double success_reward = 50.0;     ///< Sparse task reward per policy step at the goal (thesis).
  bool dense_reward = false;        ///< Ablation: task reward −dense_weight·d every step instead of the sparse one.
  double dense_weight = 1.0;        ///< Weight of the dense task reward (1/m).
  bool intrinsic_reward = true;     ///< Count-based intrinsic reward (ablation: off).
  double intrinsic_weight = 0.3;    ///< Its weight (thesis).
  double intrinsic_offset = 0.25;   ///< w = 1/(d_goal + offset) (m) (thesis eq. 3.18).
  double intrinsic_decay = 10.0;    ///< e^{−decay (n − 1)} (thesis eq. 3.17).
  double collision_penalty = 0.0;   ///< Reward of a colliding step (thesis: termination only, 0).
  // --- fabric ---
  fabrics::FabricParams fabric{};   ///< The controller's parameters (library defaults).
  fabrics::KeypointBox keypoints{}; ///< Keypoint box of the goal frame (Panda: the hand's, set by the trainer).
};

/// What the trainer reads from the environments between updates (then clears).
struct EpisodeStats {
  std::int64_t episodes = 0;    ///< Episodes finished.
  std::int64_t successes = 0;   ///< Of them, reached the keypoint threshold at some policy step.
  std::int64_t collisions = 0;  ///< Ended by a collision.
  std::int64_t switched = 0;    ///< Turned the fabrics switch on (with EnvConfig::takeover: ended with pure fabrics driving).
  double unique_cells = 0;      ///< Sum of unique exploration cells visited per episode.
  /// Adds \p o.
  void merge(const EpisodeStats& o) {
    episodes += o.episodes, successes += o.successes, collisions += o.collisions, switched += o.switched;
    unique_cells += o.unique_cells;
  }
};

/// Source of training problems: a shared, read-only pool drawn up front (procedural families and
/// dataset problems, in the mix the trainer configures). Each episode picks one at random.
using ProblemPool = std::shared_ptr<const std::vector<fabrics::Problem>>;

/// The environment for a robot with N joints. Satisfies ppo's Env concept (obs_dim, act_dim,
/// reset(seed), step(action)); reset_to() and result() serve evaluation. Movable, not copyable.
template <int N>
class FabricEnv {
 public:
  /// An observation.
  using Obs = Eigen::VectorXf;

  /// An environment over \p model (shared, read-only) drawing episodes from \p pool (may be empty
  /// for evaluation-only use). \throws Error for inconsistent rates or grids.
  FabricEnv(std::shared_ptr<const fabrics::RobotModel<N>> model, EnvConfig cfg, ProblemPool pool = nullptr);

  // --- sizes ---------------------------------------------------------------------------------------
  /// Width of the static BPS block (3·R³).
  [[nodiscard]] Eigen::Index bps_size() const { return 3 * cfg_.bps.size(); }
  /// Width of the exploration-map block (E³, 0 when off).
  [[nodiscard]] Eigen::Index explore_size() const { return cfg_.exploration_map ? cfg_.explore.size() : 0; }
  /// Width of the flat features: goal keypoints 24, q N, EE keypoints 24, fabric q, q̇, q̈ 3N, dynamic
  /// BPS (one distance per collision sphere), fabrics switch 1, episode progress 1.
  [[nodiscard]] Eigen::Index proprio_size() const { return 24 + N + 24 + 3 * N + spheres_ + 2; }
  /// Observation width: [BPS | exploration map | flat features].
  [[nodiscard]] Eigen::Index obs_dim() const { return bps_size() + explore_size() + proprio_size(); }
  /// Action width: EE translation 3 + rotation 3, joint target N (if joint_action), switch 1.
  [[nodiscard]] Eigen::Index act_dim() const { return 6 + (cfg_.joint_action ? N : 0) + 1; }

  // --- curriculum ----------------------------------------------------------------------------------
  /// Curriculum stage 1: intrinsic reward only and the switch forced off; stage 2: all rewards, switch free.
  void set_stage(int stage) {
    if (stage != 1 && stage != 2) throw Error("FabricEnv::set_stage: stage must be 1 or 2");
    stage_ = stage;
  }
  /// The current stage.
  [[nodiscard]] int stage() const { return stage_; }
  /// Episode statistics since the last take_stats().
  EpisodeStats take_stats() {
    EpisodeStats s = stats_;
    stats_ = {};
    return s;
  }

  // --- ppo Env concept -----------------------------------------------------------------------------
  /// Starts an episode on a problem of the pool picked by \p seed. \throws Error with no pool.
  Obs reset(std::uint64_t seed);

  /// Starts an episode on \p problem (copied, its allowed contacts applied). \throws Error naming the problem for a
  /// wrong start size, frame or allowed-contact link.
  Obs reset_to(const fabrics::Problem& problem);

  /// Applies \p action (clipped to ±1) for one policy step (ticks_per_action() fabric steps) and
  /// returns the next observation, the reward, terminated (a world or self collision) and truncated
  /// (the episode's time is up). \throws Error for a wrong size, a non-finite action, or no episode.
  ppo::StepResult step(const Eigen::VectorXf& action);

  // --- evaluation ----------------------------------------------------------------------------------
  /// Metrics of the current (or last) episode, as fabrics::evaluate_problem reports them: success at
  /// the keypoint threshold and strictly (1 cm / 15°), measured at every fabric step until strict
  /// success or a collision (the episode itself goes on to its end);
  /// reaction_time is left to the caller (policy inference + BPS update).
  [[nodiscard]] const fabrics::ProblemResult& result() const { return result_; }
  /// Time of the last BPS update (s of wall time).
  [[nodiscard]] double last_bps_seconds() const { return bps_seconds_; }
  /// Whether the fabrics switch is on.
  [[nodiscard]] bool switch_on() const { return switch_on_; }
  /// Unique exploration cells visited in this episode.
  [[nodiscard]] int unique_cells() const { return map_.unique(); }
  /// The exploration map of this episode.
  [[nodiscard]] const ExplorationMap& exploration_map() const { return map_; }
  /// The fabric's state.
  [[nodiscard]] const fabrics::FabricState<N>& fabric_state() const { return state_; }
  /// The configuration.
  [[nodiscard]] const EnvConfig& config() const { return cfg_; }
  /// Fabric steps per policy step.
  [[nodiscard]] int ticks_per_action() const { return ticks_per_action_; }
  /// Policy steps per episode.
  [[nodiscard]] int max_actions() const { return max_actions_; }
  /// The fabric controller.
  [[nodiscard]] const fabrics::FabricController<N>& fabric() const { return fabric_; }
  /// Position of the goal frame after the last step (m).
  [[nodiscard]] const Eigen::Vector3d& ee_position() const { return ee_position_; }
  /// Records the motion of every following episode into \p rec (null: stop), every \p every fabric
  /// steps and at a collision; a reset starts the recording anew.
  void set_recording(fabrics::Recording* rec, int every = 2) {
    if (every < 1) throw Error("FabricEnv::set_recording: every must be at least 1");
    rec_ = rec, rec_every_ = every;
  }

 private:
  const fabrics::KinematicsData<N>& current_kin() const { return cfg_.dynamics ? sim_->kinematics_data() : kin_; }

  void finish_episode();

  void apply_action(const Eigen::VectorXd& a);

  // One fabric step (and the simulator's substeps); metrics; true on a collision.
  // Metrics stop at strict success or a collision, as in fabrics::evaluate_problem; the episode goes on.
  bool tick(double dt);

  void update_bps();
  void update_bps_if_moving();

  void build_observation();
  // The fabric as fabrics::evaluate_problem sets it up (pure fabrics): the goal, the approach
  // configuration where the problem has one, the joint attractor toward q_neutral at its gains.
  void set_pure_fabrics();

  std::shared_ptr<const fabrics::RobotModel<N>> model_;
  EnvConfig cfg_;
  ProblemPool pool_;
  fabrics::FabricController<N> fabric_;
  fabrics::KinematicsData<N> kin_;
  fabrics::CollisionChecker<N> checker_;
  std::optional<fabrics::Simulator<N>> sim_;
  std::unique_ptr<fabrics::World> world_ = std::make_unique<fabrics::World>();  // stable address for fabric and simulator
  fabrics::FabricState<N> state_;
  fabrics::Vec<N> q_robot_ = fabrics::Vec<N>::Zero(), qdd_prev_ = fabrics::Vec<N>::Zero();
  Eigen::Isometry3d goal_ = Eigen::Isometry3d::Identity();
  std::array<Eigen::Vector3d, 8> goal_kp_{};
  bool has_goal_q_ = false;                      // the problem gives goal.configuration
  fabrics::Vec<N> goal_q_ = fabrics::Vec<N>::Zero();
  Eigen::Vector3d ee_position_ = Eigen::Vector3d::Zero(), p_prev_ = Eigen::Vector3d::Zero();
  int frame_ = 0, spheres_ = 0, ticks_per_action_ = 30, max_actions_ = 40, actions_ = 0, stage_ = 2;
  bool moving_ = false, switch_on_ = false, ever_success_ = false, in_episode_ = false, first_tick_ = true;
  ExplorationMap map_;
  std::vector<int> visited_now_;
  std::vector<double> errors_;  // the hand's keypoint error at the start of every policy step (stall_progress)
  int window_steps_ = 1;        // stall_window in policy steps
  Obs obs_;
  EpisodeStats stats_;
  fabrics::ProblemResult result_;
  fabrics::EvalOptions metrics_;  // thresholds of result_ (keypoint box and threshold from cfg_; strict 1 cm / 15°)
  double bps_seconds_ = 0;
  fabrics::Recording* rec_ = nullptr;
  int rec_every_ = 2, ticks_ = 0;
};

// The members are defined in fabric_env_impl.hpp and compiled once, for the bundled robots' DOFs,
// in fabric_env.cpp (CMake target trainer_core): a file that includes this header compiles none of
// them.
extern template class FabricEnv<6>;
extern template class FabricEnv<7>;

}  // namespace trainer
