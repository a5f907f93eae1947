/// \file
/// The controller's limit algorithms as free functions over explicit inputs (model/data style):
/// the (Mₑ + αI) acceleration/jerk rule (thesis eq. 3.8–3.10), the per-joint acceleration box that
/// keeps velocity and position inside their limits with room to brake, and the braking bound they
/// share. FabricController calls them; they are tested alone. Units: SI (rad, rad/s, rad/s², s).
#pragma once

#include <fabrics/robot/model.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

namespace fabrics {

/// Per-joint acceleration bound q̈′ = min(q̈_max, Δt q⃛_max / 2) of \p model at step \p dt (thesis eq. 3.8):
/// an acceleration inside it changes by at most q⃛_max Δt to or from 0 in one step.
template <int N>
[[nodiscard]] Vec<N> acceleration_bound(const RobotModel<N>& model, double dt) {
  return model.qdd_max.cwiseMin(0.5 * dt * model.qddd_max);
}

/// The result of limit_acceleration.
template <int N>
struct LimitedAcceleration {
  Vec<N> qdd;          ///< −(Mₑ + αI)⁻¹ f
  double alpha = 0.0;  ///< α (0 when the unlimited acceleration was inside the bound)
};

/// The (Mₑ + αI) rule (thesis eq. 3.9–3.10): q̈ = −(Mₑ + αI)⁻¹ f with α = 0 when that is inside
/// |q̈ⱼ| ≤ \p bound ⱼ, else found by bisection on Mₑ's eigen-decomposition (negative eigenvalues of a
/// numerically indefinite Mₑ are clipped to 0).
///
/// What it promises: the returned q̈ is inside the bound (for a positive bound and finite inputs),
/// and either α = 0, or α is the upper end of a bracket [α_lo, α] with α_lo's acceleration outside
/// the bound and α − α_lo ≤ 1e-9 α, or α ≤ 2⁻¹⁰⁰ of the first feasible α tried (α_lo = 0 throughout:
/// any tiny α is enough). It does not promise the globally smallest feasible α: each |q̈ⱼ(α)| need
/// not be monotone in α (only ‖q̈(α)‖ is), so a smaller feasible α may exist in another interval.
template <int N>
[[nodiscard]] LimitedAcceleration<N> limit_acceleration(const Mat<N, N>& M, const Vec<N>& f, const Vec<N>& bound) {
  auto inside = [&](const Vec<N>& a) { return (a.cwiseAbs() - bound).maxCoeff() <= 0; };
  LimitedAcceleration<N> out;
  const Eigen::LLT<Mat<N, N>> llt(M);
  out.qdd = -llt.solve(f);
  if (llt.info() == Eigen::Success && out.qdd.allFinite() && inside(out.qdd)) return out;
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(M);
  const Vec<N> lambda = es.eigenvalues().cwiseMax(0.0);
  const Vec<N> ftil = es.eigenvectors().transpose() * f;
  auto accel = [&](double alpha) -> Vec<N> { return -(es.eigenvectors() * (ftil.array() / (lambda.array() + alpha)).matrix()); };
  double lo = 0.0, hi = std::max(1e-6, lambda.maxCoeff());
  for (int grow = 0; grow < 200 && !inside(accel(hi)); ++grow) hi *= 4.0;
  for (int it = 0; it < 100 && hi - lo > 1e-9 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (inside(accel(mid)) ? hi : lo) = mid;
  }
  out.qdd = accel(hi);
  out.alpha = hi;
  return out;
}

/// Largest acceleration toward a limit at distance \p s (moving toward it at \p v) such that after
/// one step of \p dt the joint can still stop before the limit braking at \p brake (> 0).
[[nodiscard]] inline double brake_limit(double s, double v, double dt, double brake) {
  const double s0 = s - dt * v;  // distance left after coasting one step
  const double disc = brake * brake * dt * dt + 8.0 * brake * (s0 + 0.5 * dt * v);
  const double u = disc > 0 ? 0.5 * (-brake * dt + std::sqrt(disc)) : -brake * dt;  // allowed next velocity
  return (u - v) / dt;
}

/// Per-joint acceleration box [lo, hi] for a step of \p dt from (\p q, \p qd): inside the
/// acceleration/jerk bound \p bound, the next velocity inside ±\p qd_max, and the next position
/// inside the limits with room to brake at 0.98 \p bound (so the limits hold at every later step).
/// A joint already over speed gets the braking acceleration; a joint whose position and velocity
/// bounds conflict gets their midpoint clipped to the bound. Continuous joints have no position bound.
template <int N>
void joint_box(const RobotModel<N>& model, const Vec<N>& q, const Vec<N>& qd, double dt, const Vec<N>& bound, const Vec<N>& qd_max,
               Vec<N>& lo, Vec<N>& hi) {
  for (int j = 0; j < N; ++j) {
    double l = std::max(-bound[j], (-qd_max[j] - qd[j]) / dt);
    double h = std::min(bound[j], (qd_max[j] - qd[j]) / dt);
    if (l > h) l = h = std::clamp(-qd[j] / dt, -bound[j], bound[j]);  // over speed: brake
    if (model.joint_types[j] != JointType::kContinuous) {
      const double brake = 0.98 * bound[j];
      h = std::min(h, brake_limit(model.q_max[j] - q[j], qd[j], dt, brake));
      l = std::max(l, -brake_limit(q[j] - model.q_min[j], -qd[j], dt, brake));
    }
    if (l > h) l = h = std::clamp(0.5 * (l + h), -bound[j], bound[j]);
    lo[j] = l;
    hi[j] = h;
  }
}

/// limit_acceleration's instantiation for DOF \p N (`EXTERN`: `extern` or empty). Its
/// eigen-decomposition is the heaviest code a new component list pulls in (about 12 s of g++ -O2
/// per DOF and translation unit), and it depends on N only, so fabrics::instantiations compiles it once.
#define FABRICS_LIMITS_TEMPLATES(EXTERN, N) \
  EXTERN template LimitedAcceleration<N> limit_acceleration<N>(const Mat<N, N>&, const Vec<N>&, const Vec<N>&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_LIMITS_TEMPLATES)

}  // namespace fabrics
