/// \file
/// Inverse kinematics of a frame pose: damped least squares inside the joint limits, first from a
/// seed configuration, then from seeded random restarts; the accepted solution closest to the seed
/// wins. The fabric controller uses it for its posture target (FabricController::set_goal_with_posture):
/// a joint-space attractor toward a configuration that has the goal pose takes the arm out of the
/// local minima a pure task-space attractor meets near joint limits and wrist flips.
/// Frames: robot base. Units: SI (m, rad).
#pragma once

#include <fabrics/core/types.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

namespace fabrics {

/// Settings of solve_ik. Defaults suit arm-sized robots (reach ~1 m).
struct IkOptions {
  /// Converged when the position error is below this (m).
  double position_tolerance = 1e-4;
  /// Converged when the orientation error (rotation angle) is below this (rad).
  double orientation_tolerance = 1e-3;
  /// Damped-least-squares iterations per start.
  int max_iterations = 150;
  /// Random restarts tried after the seed (each one uniform within the limits).
  int restarts = 32;
  /// Solutions gathered before the search stops and the closest to the seed is returned; the seed's
  /// own solution, when it converges, is returned at once (it is the one the arm reaches by itself).
  int solutions = 4;
  /// Damping λ (m) of the step Jᵀ(JJᵀ + λ²I)⁻¹e: keeps steps bounded near singularities.
  double damping = 0.05;
  /// Largest joint change per iteration (rad or m).
  double max_step = 0.4;
  /// Solutions stay this far inside every limited joint's range (rad or m), so the fabric's
  /// joint-limit barriers do not fight the posture.
  double limit_margin = 0.05;
  /// Orientation error weight (m/rad): an orientation error of 1 rad counts as this many metres.
  double orientation_weight = 0.3;
  /// Seed of the restarts' generator (std::mt19937_64): the same seed gives the same solution.
  unsigned long long seed = 1;
};

/// Outcome of solve_ik.
template <int N>
struct IkResult {
  bool success = false;            ///< a configuration within the tolerances (and accepted) was found
  Vec<N> q = Vec<N>::Zero();       ///< the solution, or the best attempt when success is false
  double position_error = 0.0;     ///< ‖p_goal − p(q)‖ (m)
  double orientation_error = 0.0;  ///< angle of R_goal R(q)ᵀ (rad)
  int starts = 0;                  ///< starts tried (seed included)
};

namespace internal {
/// 6-vector [p_goal − p; log(R_goal Rᵀ)] (base frame) of frame pose \p X against \p goal.
inline Vec<6> pose_error(const Eigen::Isometry3d& X, const Eigen::Isometry3d& goal) {
  Vec<6> e;
  e.head<3>() = goal.translation() - X.translation();
  const Eigen::AngleAxisd aa(goal.linear() * X.linear().transpose());
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}
}  // namespace internal

/// Configuration of \p model whose frame \p frame (index into model.frames) has pose \p goal (base
/// frame). Starts from \p q_seed (clamped into the limits), then from up to options.restarts random
/// configurations; \p accept (optional) may reject a converged configuration (e.g. one in
/// self-collision), and the search goes on. Deterministic for a given options.seed. Allocates
/// nothing per iteration; not meant for a control loop's hot path (≈ 20–50 µs per start).
/// \throws Error if the goal or seed is not finite, the frame is unknown or an option is out of range.
template <int N>
[[nodiscard]] IkResult<N> solve_ik(const RobotModel<N>& model, int frame, const Eigen::Isometry3d& goal, const Vec<N>& q_seed,
                                   const IkOptions& options = {},
                                   const typename internal::identity<std::function<bool(const Vec<N>&)>>::type& accept = nullptr) {
  if (frame < 0 || frame >= static_cast<int>(model.frames.size())) throw Error("solve_ik: no frame " + std::to_string(frame));
  if (!goal.matrix().allFinite()) throw Error("solve_ik: goal pose is not finite");
  if (!q_seed.allFinite()) throw Error("solve_ik: seed configuration is not finite");
  if (!(options.position_tolerance > 0) || !(options.orientation_tolerance > 0) || options.max_iterations < 1 ||
      options.restarts < 0 || options.solutions < 1 || !(options.damping > 0) || !(options.max_step > 0) ||
      !(options.limit_margin >= 0) || !(options.orientation_weight > 0))
    throw Error("solve_ik: an IkOptions field is out of range (tolerances, damping, max_step, orientation_weight > 0; "
                "max_iterations, solutions >= 1; restarts, limit_margin >= 0)");
  Vec<N> lo, hi;
  for (int j = 0; j < N; ++j) {
    if (model.joint_types[j] == JointType::kContinuous) {
      lo[j] = -std::numeric_limits<double>::infinity();
      hi[j] = std::numeric_limits<double>::infinity();
    } else {
      const double margin = std::min(options.limit_margin, 0.25 * (model.q_max[j] - model.q_min[j]));
      lo[j] = model.q_min[j] + margin;
      hi[j] = model.q_max[j] - margin;
    }
  }
  KinematicsData<N> kin(model);
  Mat<6, N> J;
  const double w = options.orientation_weight;
  const double lambda2 = options.damping * options.damping;
  auto errors = [&](const Vec<N>& q, double& ep, double& eo) {
    forward_kinematics(model, kin, q);
    const Vec<6> e = internal::pose_error(frame_pose(model, kin, frame), goal);
    ep = e.head<3>().norm();
    eo = e.tail<3>().norm();
  };
  // One damped-least-squares descent from q (in place); true when it converged.
  auto descend = [&](Vec<N>& q) {
    for (int it = 0; it < options.max_iterations; ++it) {
      forward_kinematics(model, kin, q);
      const Eigen::Isometry3d X = frame_pose(model, kin, frame);
      Vec<6> e = internal::pose_error(X, goal);
      if (e.head<3>().norm() < options.position_tolerance && e.tail<3>().norm() < options.orientation_tolerance) return true;
      point_jacobian(model, kin, model.frames[frame].link, X.translation(), J);
      J.template bottomRows<3>() *= w;  // orientation rows in metres
      e.tail<3>() *= w;
      // Levenberg–Marquardt-style damping: full λ far from the goal, fading near it so the last
      // millimetres converge quadratically instead of linearly.
      const double fade = std::min(1.0, 10.0 * e.norm());
      const Mat<6, 6> A = J * J.transpose() + (lambda2 * fade * fade + 1e-12) * Mat<6, 6>::Identity();
      Vec<N> dq = J.transpose() * A.ldlt().solve(e);
      const double big = dq.cwiseAbs().maxCoeff();
      if (!(big < std::numeric_limits<double>::infinity())) return false;
      if (big > options.max_step) dq *= options.max_step / big;
      q = (q + dq).cwiseMax(lo).cwiseMin(hi);
    }
    double ep, eo;
    errors(q, ep, eo);
    return ep < options.position_tolerance && eo < options.orientation_tolerance;
  };

  IkResult<N> best;
  double best_cost = std::numeric_limits<double>::infinity();  // distance to the seed among solutions
  double best_miss = std::numeric_limits<double>::infinity();  // weighted error among failures
  int found = 0;
  const Vec<N> seed = q_seed.cwiseMax(lo).cwiseMin(hi);
  std::mt19937_64 rng(options.seed);
  for (int start = 0; start <= options.restarts; ++start) {
    Vec<N> q = seed;
    if (start > 0) {
      for (int j = 0; j < N; ++j) {
        const double a = std::isfinite(lo[j]) ? lo[j] : -M_PI, b = std::isfinite(hi[j]) ? hi[j] : M_PI;
        q[j] = std::uniform_real_distribution<double>(a, b)(rng);
      }
    }
    const bool ok = descend(q) && (!accept || accept(q));
    ++best.starts;
    double ep, eo;
    errors(q, ep, eo);
    if (ok) {
      const double cost = (q - seed).squaredNorm();
      if (cost < best_cost) {
        best_cost = cost;
        best.success = true;
        best.q = q;
        best.position_error = ep;
        best.orientation_error = eo;
      }
      if (start == 0 || ++found >= options.solutions) break;
    } else if (!best.success && ep + w * eo < best_miss) {
      best_miss = ep + w * eo;
      best.q = q;
      best.position_error = ep;
      best.orientation_error = eo;
    }
  }
  return best;
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_IK_TEMPLATES(EXTERN, N) \
  EXTERN template IkResult<N> solve_ik<N>(const RobotModel<N>&, int, const Eigen::Isometry3d&, const Vec<N>&, const IkOptions&, \
                                          const std::function<bool(const Vec<N>&)>&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_IK_TEMPLATES)

}  // namespace fabrics
