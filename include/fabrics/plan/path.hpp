/// \file
/// Joint-space paths beside the fabric (README "A planner beside the fabric"): what a sampling
/// planner returns (PlanResult), the planning problem's options (PlannerOptions), a
/// limit-respecting time scaling of a path (TimedPath), and the follower that hands a path to a
/// FabricController as moving joint-space targets (PathFollower). OMPL-free: the planner itself,
/// plan_joint_path, is defined in fabrics/plan/ompl_planner.hpp (needs OMPL) and declared here, so
/// a file that only calls it needs neither OMPL's headers nor Boost's. Units: SI (rad, m, s).
#pragma once

#include <fabrics/core/types.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/clearance.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace fabrics {

/// The sampling planners of plan_joint_path (OMPL's implementations).
enum class PlannerKind {
  kAitStar,     ///< Adaptively Informed Trees (AIT*): asymptotically optimal, uses the whole time budget
  kRrtConnect,  ///< RRT-Connect: stops at the first path (then shortcut), the fast common choice
};

/// "aitstar" or "rrtconnect". \throws Error on any other name.
inline PlannerKind planner_kind(const std::string& name) {
  if (name == "aitstar") return PlannerKind::kAitStar;
  if (name == "rrtconnect") return PlannerKind::kRrtConnect;
  throw Error("planner '" + name + "': expected aitstar or rrtconnect");
}

/// Options of a joint-space planning problem over the project's own collision model.
struct PlannerOptions {
  PlannerKind planner = PlannerKind::kRrtConnect;  ///< which planner
  /// Planning time budget (s): AIT* refines until it is spent; RRT-Connect stops at its first path.
  double time = 1.0;
  /// Clearance (m) every state of the path keeps from the world (the spheres the evaluator counts;
  /// CollisionOptions): a little room for the tracking error of the executed motion. Lowered to
  /// the goal's own clearance minus 0.5 mm where the goal lies closer (a grasp).
  double clearance = 0.003;
  /// Motion validity: no sphere moves more than this (m) between two checked states of an edge,
  /// capped at the diameter of the model's smallest sphere: a sphere that moves less than its
  /// diameter between checks cannot pass through any obstacle, however thin, unseen. The
  /// joint-space step is this divided by a bound on how far any sphere moves per radian
  /// (robot_sweep_bound), so it holds at every configuration. A returned path is checked again
  /// at half that step.
  double max_sphere_travel = 0.02;
  /// A goal pose (no configuration given) becomes up to this many IK solutions, the goal region.
  int goal_samples = 5;
  /// Plan to the goal pose even where a goal configuration is given: any collision-free IK
  /// solution of the pose (goal_samples of them) ends the path. Where success is judged on the
  /// hand's pose another IK branch serves as well, and one branch may be walled in: from the
  /// starts of 30 UR5e forest problems RRT-Connect reaches 16 goal configurations and 25 goal
  /// poses (README, "Fabric first").
  bool plan_to_pose = false;
  /// Contacts that count (the evaluator's rule).
  CollisionOptions contacts;
  /// OMPL's random seed, set once per process before the first plan (0: OMPL's own). Plans stay
  /// time-limited, so a seed makes runs repeatable only up to the timing of the machine.
  unsigned long seed = 0;

  /// \throws Error naming the field that is out of range.
  void validate() const {
    if (!(time > 0 && std::isfinite(time))) throw Error("PlannerOptions::time must be positive");
    if (!(clearance >= 0 && std::isfinite(clearance))) throw Error("PlannerOptions::clearance must be >= 0");
    if (!(max_sphere_travel > 0 && std::isfinite(max_sphere_travel))) throw Error("PlannerOptions::max_sphere_travel must be positive");
    if (goal_samples < 1) throw Error("PlannerOptions::goal_samples must be >= 1");
  }
};

/// What plan_joint_path found.
template <int N>
struct PlanResult {
  bool success = false;          ///< a collision-free path from start to a goal state was found
  std::vector<Vec<N>> path;      ///< its waypoints, start first (empty on failure)
  double planning_time = 0;      ///< wall time of the whole call (s): IK goal sampling + planning
  double length = 0;             ///< joint-space length of the path (rad)
  std::string message;           ///< why it failed (empty on success)
};

/// An upper bound (m/rad) on how far any collision sphere of \p model moves per radian of joint
/// motion, at any configuration: √(Σⱼ Rⱼ²), Rⱼ bounding the distance from joint j's origin to any
/// sphere it moves (the joint offsets after it plus the farthest sphere from its link's origin).
template <int N>
double robot_sweep_bound(const RobotModel<N>& model) {
  double sphere_reach = 0;
  for (const CollisionSphere& s : model.spheres) sphere_reach = std::max(sphere_reach, s.center.norm() + s.radius);
  double sum = 0;
  for (int j = 0; j < N; ++j) {
    double r = sphere_reach;
    for (int k = j + 1; k < N; ++k) r += model.joint_origins[static_cast<std::size_t>(k)].translation().norm();
    sum += r * r;
  }
  return std::sqrt(sum);
}

/// Joint-space length (rad) of the polyline \p path.
template <int N>
double path_length(const std::vector<Vec<N>>& path) {
  double l = 0;
  for (std::size_t i = 1; i < path.size(); ++i) l += (path[i] - path[i - 1]).norm();
  return l;
}

/// \p q with each rotating joint turned by whole turns (2π) to the equivalent angle nearest \p ref
/// that its limits allow (a continuous joint: the planner's ±2π). The frames' poses are \p q's (up
/// to rounding); the joint-space way from \p ref is shorter wherever a joint's range exceeds a
/// turn (the UR arms' ±2π); a joint whose range is under a turn keeps an angle within it, and a
/// prismatic joint is left as it is. plan_joint_path applies it to the goal pose's IK solutions.
template <int N>
Vec<N> nearest_turn(const RobotModel<N>& model, Vec<N> q, const Vec<N>& ref) {
  constexpr double kTurn = 2 * M_PI;
  for (int j = 0; j < N; ++j) {
    if (model.joint_types[static_cast<std::size_t>(j)] == JointType::kPrismatic) continue;
    const double lo = std::isfinite(model.q_min[j]) ? model.q_min[j] : -kTurn, hi = std::isfinite(model.q_max[j]) ? model.q_max[j] : kTurn;
    // q + k·2π for the k nearest ref among those within the limits (|q + 2πk − ref| is convex in k)
    const double k_lo = std::ceil((lo - q[j]) / kTurn), k_hi = std::floor((hi - q[j]) / kTurn);
    if (k_lo <= k_hi) q[j] += kTurn * std::clamp(std::round((ref[j] - q[j]) / kTurn), k_lo, k_hi);
  }
  return q;
}

/// A plan of the arm from \p start to the goal in \p world (its obstacles where they are now):
/// states valid when every counted sphere keeps options.clearance from the obstacles and no
/// self-collision pair overlaps (the evaluator's checks), edges checked at options.max_sphere_travel,
/// joint limits as bounds. The goal is \p q_goal when it has N values, else IK solutions of the
/// pose \p X_goal of frame \p frame (a goal region; each solution turned nearest \p start,
/// nearest_turn). Defined in fabrics/plan/ompl_planner.hpp
/// (OMPL); the project's tools link it compiled for N = 6 and 7 (the fabrics_planner library).
/// \throws Error on bad options or a start of the wrong size; an invalid start or goal, or no path
/// in time, is a result with success false and a message.
template <int N>
PlanResult<N> plan_joint_path(const RobotModel<N>& model, const World& world, const Vec<N>& start, const std::vector<double>& q_goal,
                              const Eigen::Isometry3d& X_goal, int frame, const PlannerOptions& options);

/// A path executed rest-to-rest: each segment a quintic q(τ) = a + (b − a)(10τ³ − 15τ⁴ + 6τ⁵)
/// (zero velocity and acceleration at both ends, so the motion is C² across waypoints), its
/// duration the shortest that keeps every joint within scale × its velocity, acceleration and
/// jerk limits (peaks 15/8·Δ/T, 10/√3·Δ/T², 60·Δ/T³). Simple and limit-respecting, slower than a
/// time-optimal parameterisation: it stops at every waypoint.
template <int N>
class TimedPath {
 public:
  /// The time scaling of \p path for \p model's limits times \p scale (0, 1]. \throws Error on an
  /// empty path, a non-finite waypoint or a scale out of range.
  TimedPath(const RobotModel<N>& model, std::vector<Vec<N>> path, double scale = 0.9) : path_(std::move(path)) {
    if (path_.empty()) throw Error("TimedPath: empty path");
    if (!(scale > 0 && scale <= 1)) throw Error("TimedPath: scale must be in (0, 1]");
    for (const Vec<N>& q : path_)
      if (!q.allFinite()) throw Error("TimedPath: a waypoint is not finite");
    times_.assign(path_.size(), 0.0);
    for (std::size_t i = 1; i < path_.size(); ++i) {
      double T = 0;
      for (int j = 0; j < N; ++j) {
        const double d = std::abs(path_[i][j] - path_[i - 1][j]);
        T = std::max({T, 1.875 * d / (scale * model.qd_max[j]), std::sqrt(5.7735 * d / (scale * model.qdd_max[j])),
                      std::cbrt(60.0 * d / (scale * model.qddd_max[j]))});
      }
      times_[i] = times_[i - 1] + T;
    }
  }
  /// Total duration (s).
  [[nodiscard]] double duration() const { return times_.back(); }
  /// Position, velocity and acceleration at time \p t (clamped to [0, duration]).
  void sample(double t, Vec<N>& q, Vec<N>& qd, Vec<N>& qdd) const {
    if (t >= duration() || path_.size() == 1) {
      q = path_.back();
      qd.setZero();
      qdd.setZero();
      return;
    }
    t = std::max(t, 0.0);
    const std::size_t i = static_cast<std::size_t>(std::upper_bound(times_.begin(), times_.end(), t) - times_.begin());
    const double T = times_[i] - times_[i - 1];
    const Vec<N> d = path_[i] - path_[i - 1];
    if (!(T > 0)) {
      q = path_[i];
      qd.setZero();
      qdd.setZero();
      return;
    }
    const double u = (t - times_[i - 1]) / T, u2 = u * u, u3 = u2 * u;
    q = path_[i - 1] + d * (10 * u3 - 15 * u3 * u + 6 * u3 * u2);
    qd = d * ((30 * u2 - 60 * u3 + 30 * u3 * u) / T);
    qdd = d * ((60 * u - 180 * u2 + 120 * u3) / (T * T));
  }
  /// The waypoints.
  [[nodiscard]] const std::vector<Vec<N>>& path() const { return path_; }

 private:
  std::vector<Vec<N>> path_;
  std::vector<double> times_;  // arrival time at each waypoint
};

/// Hands a joint-space path to a FabricController as a moving target (pure pursuit): update(q)
/// finds the path point nearest \p q at or after the last one (progress never goes back) and
/// returns the point `lookahead` rad of path length beyond it, ending at the last waypoint. The
/// controller pulls toward it with its posture (JointAttractor::set_posture) and toward the
/// carrot's hand pose with its end-effector attractor, so it keeps its limits, barriers and
/// reactivity while the plan supplies the route; at the end both are the goal's.
template <int N>
class PathFollower {
 public:
  /// Follows \p path (≥ 1 waypoint) with lookahead \p lookahead (rad). \throws Error on an empty
  /// path or a lookahead that is not positive.
  explicit PathFollower(std::vector<Vec<N>> path, double lookahead = 0.3) : path_(std::move(path)), lookahead_(lookahead) {
    if (path_.empty()) throw Error("PathFollower: empty path");
    if (!(lookahead > 0 && std::isfinite(lookahead))) throw Error("PathFollower: lookahead must be positive");
    arc_.assign(path_.size(), 0.0);
    for (std::size_t i = 1; i < path_.size(); ++i) arc_[i] = arc_[i - 1] + (path_[i] - path_[i - 1]).norm();
  }
  /// The carrot for the arm at \p q.
  [[nodiscard]] Vec<N> update(const Vec<N>& q) {
    // nearest point on the segments from the current one on, within a window of lookahead ahead
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = segment_; i + 1 < path_.size() && arc_[i] <= progress_ + 2 * lookahead_; ++i) {
      const Vec<N> d = path_[i + 1] - path_[i];
      const double len2 = d.squaredNorm();
      const double u = len2 > 0 ? std::clamp((q - path_[i]).dot(d) / len2, 0.0, 1.0) : 0.0;
      const double dist = (path_[i] + u * d - q).squaredNorm();
      const double s = arc_[i] + u * std::sqrt(len2);
      if (dist < best && s >= progress_) {
        best = dist;
        progress_ = s;
        segment_ = i;
      }
    }
    return at(progress_ + lookahead_);
  }
  /// The path point at arc length \p s (clamped).
  [[nodiscard]] Vec<N> at(double s) const {
    if (s >= arc_.back()) return path_.back();
    const std::size_t i = static_cast<std::size_t>(std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin());
    const double len = arc_[i] - arc_[i - 1];
    const double u = len > 0 ? (s - arc_[i - 1]) / len : 1.0;
    return path_[i - 1] + u * (path_[i] - path_[i - 1]);
  }
  /// Whether the carrot has reached the last waypoint.
  [[nodiscard]] bool at_end() const { return progress_ + lookahead_ >= arc_.back(); }
  /// Arc length (rad) followed so far.
  [[nodiscard]] double progress() const { return progress_; }
  /// Total path length (rad).
  [[nodiscard]] double length() const { return arc_.back(); }

 private:
  std::vector<Vec<N>> path_;
  std::vector<double> arc_;
  double lookahead_;
  double progress_ = 0;
  std::size_t segment_ = 0;
};

}  // namespace fabrics
