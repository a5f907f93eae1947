/// \file
/// Evaluation of a controller on problems (DESIGN.md "Evaluation metrics"): roll out until the goal
/// is reached or the time limit passes, with the simulator in the loop (computed-torque tracking at
/// 1 kHz of the fabric's 60 Hz trajectory) or with ideal tracking (the robot is the fabric state).
/// Metrics per problem: success at the thesis's keypoint threshold (mean distance of the 8 corners of
/// the end-effector's oriented bounding box < 0.08 m) and at 1 cm / 15°, world and self collisions,
/// reaction time (wall time of one fabric step), time to goal, end-effector path length, peak joint
/// jerk of the commanded trajectory. SI units.
#pragma once

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <fabrics/controller.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robots/registry.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/sim/recording.hpp>
#include <fabrics/sim/scenes.hpp>
#include <fabrics/sim/simulator.hpp>
#include <fabrics/world/collision.hpp>

namespace fabrics {

/// The oriented box whose 8 corners are the end-effector keypoints (thesis 3.4.2), in the goal frame.
struct KeypointBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();                 ///< Box centre in the frame (m).
  Eigen::Vector3d half_extents = Eigen::Vector3d::Constant(0.05);   ///< Half side lengths (m).
  /// The registry's box of the bundled robot called \p name (robot_registry()); the default 10 cm
  /// cube for any other robot (e.g. one loaded from a URDF).
  static KeypointBox for_robot(const std::string& name) {
    const RobotEntry* e = find_robot(name);
    return e ? KeypointBox{e->keypoint_center, e->keypoint_half_extents} : KeypointBox{};
  }
  /// Box around the Panda hand and fingers in `panda_hand` (the registry's "panda" entry).
  static KeypointBox panda_hand() { return for_robot("panda"); }
  /// The 8 corners of the box placed at pose \p X (m).
  std::array<Eigen::Vector3d, 8> corners(const Eigen::Isometry3d& X) const {
    std::array<Eigen::Vector3d, 8> c;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d s((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
      c[i] = X * (center + s.cwiseProduct(half_extents));
    }
    return c;
  }
  /// Mean distance (m) between corresponding corners at poses \p A and \p B.
  double error(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B) const {
    const auto a = corners(A), b = corners(B);
    double e = 0;
    for (int i = 0; i < 8; ++i) e += (a[i] - b[i]).norm();
    return e / 8;
  }
};

/// How problems are rolled out.
struct EvalOptions {
  bool dynamics = true;          ///< Simulator in the loop (else ideal tracking).
  double time_limit = 20.0;      ///< Robot time per problem (s) (DESIGN.md).
  double control_rate = 60.0;    ///< Fabric rate (Hz) (thesis).
  double keypoint_threshold = 0.08;  ///< Thesis success threshold on the mean keypoint error (m).
  double position_tolerance = 0.01;  ///< Strict success: position error (m).
  double angle_tolerance = 15.0 * M_PI / 180.0;  ///< Strict success: orientation error (rad).
  KeypointBox keypoints;         ///< Keypoint box in the goal frame.
  bool without_obstacles = false;  ///< Drop the obstacles: the same starts and goals in free space.
  /// Set the goal with FabricController::set_goal_with_posture (a joint-space pull toward an IK
  /// solution of the goal that is clear of the obstacles) instead of set_goal.
  bool posture = false;
  /// Give the controller the problem's goal.configuration, where the set has one, for the goal
  /// approach (FabricController::set_approach_configuration: every sphere's goal position). It
  /// pulls nothing toward that configuration; without it (or without a configuration in the set)
  /// only the goal frame's link's spheres are relieved near the goal.
  bool approach_configuration = true;
  /// What counts as a collision (the base's spheres: not by default).
  CollisionOptions contacts;
};

/// What one rollout gave.
struct ProblemResult {
  std::string name;                 ///< Problem name.
  bool success_keypoint = false;    ///< Keypoint error < threshold reached before any collision (the
                                    ///< thesis's episode would have ended there, successful).
  bool success_strict = false;      ///< 1 cm / 15° reached before any collision.
  bool collision_world = false;     ///< A world contact occurred (the rollout stops there).
  bool collision_self = false;      ///< A self contact occurred.
  double time_to_goal = NAN;        ///< First time (s) of strict success (NaN if none).
  double time_to_keypoint = NAN;    ///< First time (s) of keypoint success (NaN if none).
  double duration = 0;              ///< Robot time rolled out (s).
  double path_length = 0;           ///< Path length of the goal frame (m).
  double peak_jerk = 0;             ///< Largest |Δq̈|/dt of the commanded trajectory (rad/s³).
  double reaction_time = 0;         ///< Median wall time of one fabric step (s).
  double final_position_error = 0;  ///< At the end (m).
  double final_angle_error = 0;     ///< At the end (rad).
  double final_keypoint_error = 0;  ///< At the end (m).
  double goal_clearance = NAN;      ///< Sphere–obstacle clearance of goal.configuration (m; NaN if none given).
};

/// Adds one pose \p X of the goal frame at robot time \p t (s) to the metrics \p r of a rollout toward
/// \p goal: path length (from \p p_prev, updated), final errors, first times of keypoint and strict
/// success. Shared by evaluate_problem and the example trainer's environment.
inline void record_pose(ProblemResult& r, Eigen::Vector3d& p_prev, const Eigen::Isometry3d& X, const Eigen::Isometry3d& goal,
                        double t, const EvalOptions& opt) {
  r.path_length += (X.translation() - p_prev).norm();
  p_prev = X.translation();
  r.final_position_error = (X.translation() - goal.translation()).norm();
  r.final_angle_error = Eigen::AngleAxisd(X.linear().transpose() * goal.linear()).angle();
  r.final_keypoint_error = opt.keypoints.error(X, goal);
  if (r.final_keypoint_error < opt.keypoint_threshold && !r.success_keypoint) r.success_keypoint = true, r.time_to_keypoint = t;
  if (r.final_position_error <= opt.position_tolerance && r.final_angle_error <= opt.angle_tolerance && !r.success_strict)
    r.success_strict = true, r.time_to_goal = t;
}

/// \throws Error, naming \p who and the problem, unless the problem's start has N values.
template <int N>
void check_start(const Problem& problem, const char* who) {
  if (static_cast<int>(problem.start.size()) != N)
    throw Error(std::string(who) + " '" + problem.name + "': start has " + std::to_string(problem.start.size()) + " values, expected " +
                std::to_string(N));
}

/// The rollout loop shared by every way of driving the arm (evaluate_problem's fabric, the
/// planners of fabrics/plan/plan_evaluation.hpp): from the problem's start, \p step(s, dt) gives the
/// commanded state one control tick later; the simulator tracks it (or ideal tracking places the
/// arm there) in \p world, which is advanced in time; contacts end the rollout, strict success
/// ends it too. \p world is the rollout's own copy (allowed contacts applied). reaction_time is the
/// median wall time of one \p step call. With \p rec, the motion is recorded every
/// \p record_every ticks (and at the first and last).
template <int N, class Step>
ProblemResult evaluate_rollout(const RobotModel<N>& model, const Problem& problem, const EvalOptions& opt, World& world, Step&& step,
                               Recording* rec = nullptr, int record_every = 2) {
  check_start<N>(problem, "evaluate_rollout");
  ProblemResult r;
  r.name = problem.name;
  const int frame = model.frame_index(problem.goal.frame);
  FabricState<N> s;
  s.q = Eigen::Map<const Vec<N>>(problem.start.data());
  const bool has_configuration = static_cast<int>(problem.goal.configuration.size()) == N;
  SimParams<N> sim_params;
  sim_params.contacts = opt.contacts;
  Simulator<N> sim(model, sim_params);
  sim.set_world(opt.dynamics ? &world : nullptr);
  sim.reset(s.q, s.qd);
  KinematicsData<N> kin(model);
  CollisionChecker<N> cc(model, opt.contacts);
  const double dt = 1.0 / opt.control_rate;
  const int sub = std::max(1, static_cast<int>(std::lround(dt * sim.params().rate)));
  const int ticks = static_cast<int>(std::ceil(opt.time_limit / dt - 1e-9));
  std::vector<double> step_times;
  step_times.reserve(ticks);
  Vec<N> qdd_prev = Vec<N>::Zero(), q_robot = s.q;
  if (has_configuration) {
    forward_kinematics(model, kin, Vec<N>(Eigen::Map<const Vec<N>>(problem.goal.configuration.data())));
    sphere_kinematics(model, kin);
    r.goal_clearance = sphere_clearance(model, kin, world, opt.contacts);
  }
  forward_kinematics(model, kin, q_robot);
  Eigen::Vector3d p_prev = frame_pose(model, kin, frame).translation();
  if (rec) {
    *rec = Recording();
    rec->dt = record_every * dt;
    rec->add(0.0, kin, world, p_prev);
  }
  // Goal metrics from kinematics already placed at the robot's state (no second pass).
  auto measure = [&](const KinematicsData<N>& at, double t) {
    record_pose(r, p_prev, frame_pose(model, at, frame), problem.goal.X_BG, t, opt);
  };
  for (int tick = 0; tick < ticks; ++tick) {
    const auto t0 = std::chrono::steady_clock::now();
    const FabricState<N> next = step(static_cast<const FabricState<N>&>(s), dt);
    step_times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    if (tick > 0) r.peak_jerk = std::max(r.peak_jerk, ((next.qdd - qdd_prev) / dt).cwiseAbs().maxCoeff());
    qdd_prev = next.qdd;
    bool hit = false;
    if (opt.dynamics) {
      for (int k = 1; k <= sub && !hit; ++k) {
        const double a = static_cast<double>(k) / sub;
        FabricState<N> d;
        d.q = (1 - a) * s.q + a * next.q;
        d.qd = (1 - a) * s.qd + a * next.qd;
        d.qdd = (next.qd - s.qd) / dt;
        const SimReport& rep = sim.track(d);
        r.collision_world |= rep.contacts.world_contacts > 0;
        r.collision_self |= rep.contacts.self_contacts > 0;
        hit = rep.contacts.any();
      }
      q_robot = sim.q();  // the monitor placed sim.kinematics_data() there
    } else {
      world.advance(dt);
      q_robot = next.q;
      forward_kinematics(model, kin, q_robot);
      sphere_kinematics(model, kin);
      const CollisionReport rep = cc.check(kin, world);
      r.collision_world |= rep.world_contacts > 0;
      r.collision_self |= rep.self_contacts > 0;
      hit = rep.any();
    }
    s = next;
    r.duration = (tick + 1) * dt;
    const KinematicsData<N>& at = opt.dynamics ? sim.kinematics_data() : kin;
    if (rec && (hit || (tick + 1) % record_every == 0 || tick + 1 == ticks))
      rec->add(r.duration, at, world, frame_pose(model, at, frame).translation());
    if (hit) break;  // a collision ends the rollout: nothing after it counts
    measure(at, r.duration);
    if (r.success_strict) {
      if (rec && (tick + 1) % record_every != 0 && tick + 1 != ticks) rec->add(r.duration, at, world, frame_pose(model, at, frame).translation());
      break;
    }
  }
  if (rec) rec->step_times = step_times;
  std::sort(step_times.begin(), step_times.end());
  r.reaction_time = step_times.empty() ? 0 : step_times[step_times.size() / 2];
  return r;
}

/// The rollout's own copy of the problem's world: empty with EvalOptions::without_obstacles, else
/// the problem's obstacles with its allowed contacts applied.
template <int N>
World rollout_world(const RobotModel<N>& model, const Problem& problem, const EvalOptions& opt) {
  World world = opt.without_obstacles ? World() : problem.world;
  if (!opt.without_obstacles) apply_allowed_contacts(model, problem, world);
  return world;
}

/// Rolls out \p problem with a FabricController of \p params on \p model (evaluate_rollout with the
/// fabric's step). With \p rec, the motion is recorded every \p record_every control ticks (and at
/// the first and last) for replay.
template <int N>
ProblemResult evaluate_problem(const RobotModel<N>& model, const FabricParams& params, const Problem& problem,
                               const EvalOptions& opt, Recording* rec = nullptr, int record_every = 2) {
  check_start<N>(problem, "evaluate_problem");
  World world = rollout_world(model, problem, opt);
  FabricController<N> fabric(model, params);
  fabric.set_world(&world);
  const int frame = model.frame_index(problem.goal.frame);
  const Vec<N> start = Eigen::Map<const Vec<N>>(problem.start.data());
  const bool has_configuration = static_cast<int>(problem.goal.configuration.size()) == N;
  bool posture_found = false;
  if (opt.posture)
    posture_found = fabric.set_goal_with_posture(problem.goal.X_BG, start, frame).success;
  else
    fabric.set_goal(problem.goal.X_BG, frame);
  if (opt.approach_configuration && has_configuration && !posture_found)
    fabric.set_approach_configuration(Eigen::Map<const Vec<N>>(problem.goal.configuration.data()));
  return evaluate_rollout(model, problem, opt, world, [&](const FabricState<N>& s, double dt) { return fabric.step(s, dt); }, rec,
                          record_every);
}

/// Aggregate metrics of a problem set.
struct EvalSummary {
  int problems = 0;                 ///< Problems rolled out.
  double success_keypoint = 0;      ///< Fraction successful at the keypoint threshold.
  double success_strict = 0;        ///< Fraction successful at 1 cm / 15°.
  double collision = 0;             ///< Fraction with any collision.
  double collision_world = 0;       ///< Fraction with a world collision.
  double collision_self = 0;        ///< Fraction with a self collision.
  double reaction_time = 0;         ///< Median over problems of the median step time (s).
  double time_to_goal = NAN;        ///< Median time to strict goal over successful problems (s).
  double path_length = NAN;         ///< Median goal-frame path length over strict successes (m).
  double peak_jerk = 0;             ///< Median over problems of the peak jerk (rad/s³).
  double goal_clearance = NAN;      ///< Median goal clearance over problems that give one (m).
  double final_position_error = NAN;      ///< Median over problems of the final position error (m).
  double final_position_error_p90 = NAN;  ///< Its 90th percentile (m).
  double final_angle_error = NAN;         ///< Median over problems of the final orientation error (rad).
  double final_angle_error_p90 = NAN;     ///< Its 90th percentile (rad).
};

/// Aggregates \p results.
inline EvalSummary summarize(const std::vector<ProblemResult>& results) {
  EvalSummary s;
  s.problems = static_cast<int>(results.size());
  if (results.empty()) return s;
  // The p-quantile with linear interpolation between order statistics (p = 0.5: the median).
  auto quantile = [](std::vector<double> v, double p) {
    if (v.empty()) return static_cast<double>(NAN);
    std::sort(v.begin(), v.end());
    const double h = p * static_cast<double>(v.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(std::floor(h)), hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  auto median = [&](const std::vector<double>& v) { return quantile(v, 0.5); };
  std::vector<double> rt, ttg, pl, jerk, gc, pe, ae;
  for (const ProblemResult& r : results) {
    s.success_keypoint += r.success_keypoint;
    s.success_strict += r.success_strict;
    s.collision += (r.collision_world || r.collision_self);
    s.collision_world += r.collision_world;
    s.collision_self += r.collision_self;
    rt.push_back(r.reaction_time);
    pe.push_back(r.final_position_error);
    ae.push_back(r.final_angle_error);
    jerk.push_back(r.peak_jerk);
    if (!std::isnan(r.goal_clearance)) gc.push_back(r.goal_clearance);
    if (r.success_strict) ttg.push_back(r.time_to_goal), pl.push_back(r.path_length);
  }
  const double n = static_cast<double>(results.size());
  s.success_keypoint /= n, s.success_strict /= n, s.collision /= n, s.collision_world /= n, s.collision_self /= n;
  s.reaction_time = median(rt);
  s.time_to_goal = median(ttg);
  s.path_length = median(pl);
  s.peak_jerk = median(jerk);
  s.goal_clearance = median(gc);
  s.final_position_error = median(pe);
  s.final_position_error_p90 = quantile(pe, 0.9);
  s.final_angle_error = median(ae);
  s.final_angle_error_p90 = quantile(ae, 0.9);
  return s;
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_EVALUATION_TEMPLATES(EXTERN, N) \
  EXTERN template ProblemResult evaluate_problem<N>(const RobotModel<N>&, const FabricParams&, const Problem&, const EvalOptions&, \
                                                    Recording*, int);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_EVALUATION_TEMPLATES)

}  // namespace fabrics
