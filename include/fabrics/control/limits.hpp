/// \file
/// The controller's limit algorithms as free functions over explicit inputs (model/data style):
/// the (Mₑ + αI) acceleration/jerk rule (thesis eq. 3.8–3.10), the per-joint acceleration box that
/// keeps velocity and position inside their limits with room to brake, and the braking bound they
/// share. FabricController calls them; they are tested alone. Units: SI (rad, rad/s, rad/s², s).
#pragma once

#include <fabrics/robot/model.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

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
  int trials = 0;      ///< factorisations of Mₑ + αI it took (1 when α = 0)
};

namespace internal {
/// Full unrolling of the fixed-trip loops below (so their scalars stay in registers).
#if defined(__clang__)
#define FABRICS_UNROLL _Pragma("unroll")
#elif defined(__GNUC__)
#define FABRICS_UNROLL _Pragma("GCC unroll 16")
#else
#define FABRICS_UNROLL
#endif
/// LDLᵀ factorisation of M + σI for a fixed-size symmetric matrix M (its lower triangle is read),
/// written out for small N: fully unrolled scalar code whose entries stay in registers. Eigen's
/// LLT runs its blocked code on dynamic-size blocks even for a 7×7 matrix (BM_PandaLimiter: the
/// (Mₑ + αI) rule's trials cost several times their arithmetic). Right-looking (each pivot updates
/// the trailing matrix at once), so the dependency chain a column adds is one division and one
/// multiply-add, and no square root.
template <int N>
struct SmallLDLT {
  double l[N][N];   ///< unit lower factor: l[i][j] for i > j
  double inv_d[N];  ///< 1 / Dⱼ
  /// Factors \p M + \p shift·I; false (the factor unusable) where a pivot is not positive or not
  /// finite, i.e. M + σI is not numerically positive definite.
  bool compute(const Mat<N, N>& M, double shift = 0.0) {
    double a[N][N];  // the trailing matrix's lower triangle
    FABRICS_UNROLL
    for (int k = 0; k < N; ++k) {
      FABRICS_UNROLL
      for (int i = k; i < N; ++i) a[i][k] = M(i, k);
    }
    bool ok = true;
    FABRICS_UNROLL
    for (int j = 0; j < N; ++j) {
      const double d = a[j][j] + shift;
      ok &= d > 0 && d < std::numeric_limits<double>::infinity();
      const double inv = 1.0 / d;
      inv_d[j] = inv;
      FABRICS_UNROLL
      for (int i = j + 1; i < N; ++i) l[i][j] = a[i][j] * inv;
      FABRICS_UNROLL
      for (int k = j + 1; k < N; ++k) {
        FABRICS_UNROLL
        for (int i = k; i < N; ++i) a[i][k] -= l[i][j] * a[k][j];
      }
    }
    return ok;
  }
  /// x = (LDLᵀ)⁻¹ \p b (after a successful compute()).
  [[nodiscard]] Vec<N> solve(const Vec<N>& b) const {
    double y[N];
    FABRICS_UNROLL
    for (int i = 0; i < N; ++i) y[i] = b[i];
    FABRICS_UNROLL
    for (int j = 0; j < N; ++j) {
      FABRICS_UNROLL
      for (int i = j + 1; i < N; ++i) y[i] -= l[i][j] * y[j];
    }
    FABRICS_UNROLL
    for (int i = 0; i < N; ++i) y[i] *= inv_d[i];
    FABRICS_UNROLL
    for (int j = N - 1; j > 0; --j) {
      FABRICS_UNROLL
      for (int i = 0; i < j; ++i) y[i] -= l[j][i] * y[j];
    }
    Vec<N> x;
    FABRICS_UNROLL
    for (int i = 0; i < N; ++i) x[i] = y[i];
    return x;
  }
};
#undef FABRICS_UNROLL
}  // namespace internal

/// The (Mₑ + αI) rule (thesis eq. 3.9–3.10): q̈ = −(Mₑ + αI)⁻¹ f with α = 0 when that is inside
/// |q̈ⱼ| ≤ \p bound ⱼ, else the α where the largest ratio r = |q̈ⱼ|/boundⱼ reaches 1, found on a
/// bracket, one LDLᵀ factorisation of Mₑ + αI a trial (internal::SmallLDLT; an α where Mₑ + αI is
/// not numerically positive definite counts as outside the bound). The bracket starts at
/// [0, ‖f‖₂ / minⱼ boundⱼ]: for Mₑ ⪰ 0, ‖(Mₑ + αI)⁻¹f‖₂ ≤ ‖f‖₂/α, so its upper end is inside
/// (it is grown where rounding or an indefinite Mₑ says otherwise). The root is sought on 1/r − 1,
/// which is nearly linear in α (r falls as 1/α once α ≫ ‖Mₑ‖): the secant through the last two
/// trials where it falls inside the bracket, else false position (Illinois), a bisection where the
/// bracket has not halved in four trials, and every trial at least 0.4e-9 α from the bracket's
/// ends, so the one next to a converged end closes it. About 6 to 9 trials a limiting tick
/// (LimitedAcceleration::trials; BM_PandaLimiter and BM_UR5eLimiter report them), against the
/// 30-odd of the eigen-decomposition and bisection this replaced.
///
/// What it promises: the returned q̈ is inside the bound (for a positive bound and finite inputs),
/// and either α = 0, or α is the upper end of a bracket [α_lo, α] with α_lo's acceleration outside
/// the bound and α − α_lo ≤ 1e-9 α, or α ≤ 2⁻¹⁰⁰ of the first feasible α tried (α_lo = 0 throughout:
/// any tiny α is enough). It does not promise the globally smallest feasible α: each |q̈ⱼ(α)| need
/// not be monotone in α (only ‖q̈(α)‖ is), so a smaller feasible α may exist in another interval.
template <int N>
[[nodiscard]] LimitedAcceleration<N> limit_acceleration(const Mat<N, N>& M, const Vec<N>& f, const Vec<N>& bound) {
  LimitedAcceleration<N> out;
  internal::SmallLDLT<N> llt;
  // q̈(α) and its largest |q̈ⱼ|/boundⱼ (+∞ where Mₑ + αI does not factor or q̈ is not finite)
  auto trial = [&](double alpha, Vec<N>& a) {
    ++out.trials;
    if (!llt.compute(M, alpha)) return std::numeric_limits<double>::infinity();
    a = -llt.solve(f);
    const double r = (a.cwiseAbs().array() / bound.array()).maxCoeff();
    return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
  };
  // a trial that factored with its q̈ inside the bound (the exact test; r only steers the search)
  auto feasible = [&](double r, const Vec<N>& a) {
    return r < std::numeric_limits<double>::infinity() && (a.cwiseAbs() - bound).maxCoeff() <= 0;
  };
  double r_lo = trial(0.0, out.qdd);
  if (feasible(r_lo, out.qdd)) return out;
  // the bracket [lo, hi]: lo outside, hi inside; g = 1/r − 1 (< 0 outside, ≥ 0 inside up to rounding)
  Vec<N> a_hi = Vec<N>::Zero();
  // (the floor: where f = 0 and Mₑ is indefinite, the growth below must still reach past −λ_min)
  double lo = 0.0, hi = std::max(f.norm() / bound.minCoeff(), 1e-9 * (1.0 + M.diagonal().cwiseAbs().maxCoeff()));
  double r_hi = trial(hi, a_hi);
  for (int grow = 0; grow < 200 && !feasible(r_hi, a_hi); ++grow) {
    lo = hi, r_lo = r_hi;
    hi *= 4.0;
    r_hi = trial(hi, a_hi);
  }
  auto g = [](double r) { return r < std::numeric_limits<double>::infinity() ? 1.0 / r - 1.0 : -1.0; };
  double g_lo = g(r_lo), g_hi = g(r_hi);
  const double first_hi = hi;
  int side = 0;  // the end the last trial replaced (Illinois: a second time in a row halves the other end's g)
  double width = hi - lo;
  Vec<N> a;
  double x0 = lo, g0 = g_lo, x1 = hi, g1 = g_hi;  // the last two trials (the secant's points)
  for (int it = 0; it < 410 && hi - lo > 1e-9 * hi && !(lo == 0.0 && hi <= 0x1p-100 * first_hi); ++it) {
    double mid = g1 != g0 ? x1 - g1 * (x1 - x0) / (g1 - g0) : lo;
    if (!(mid > lo && mid < hi)) mid = g_hi - g_lo > 0 ? hi - g_hi * (hi - lo) / (g_hi - g_lo) : 0.5 * (lo + hi);
    // bisect where neither rule stays inside the bracket or it did not halve within four trials (so
    // 4k trials halve it k times: with α_lo = 0 throughout, 400 take α to 2⁻¹⁰⁰ of the first)
    if (!(mid > lo && mid < hi) || (it % 4 == 3 && hi - lo > 0.5 * width)) mid = 0.5 * (lo + hi);
    if (it % 4 == 3) width = hi - lo;
    // at least half the tolerance from either end: a trial next to a converged end closes the bracket
    const double tol = 0.4e-9 * hi;
    if (hi - lo > 2 * tol) mid = std::clamp(mid, lo + tol, hi - tol);
    const double r = trial(mid, a);
    x0 = x1, g0 = g1, x1 = mid, g1 = g(r);
    if (feasible(r, a)) {
      hi = mid, g_hi = g1, a_hi = a;
      if (side == 1) g_lo *= 0.5;
      side = 1;
    } else {
      lo = mid, g_lo = g1;
      if (side == -1) g_hi *= 0.5;
      side = -1;
    }
  }
  out.qdd = a_hi;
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

/// limit_acceleration's instantiation for DOF \p N (`EXTERN`: `extern` or empty). It depends on N
/// only, so fabrics::instantiations compiles it once (it was the heaviest code a new component list
/// pulled in while it held an eigen-decomposition, about 12 s of g++ -O2 per DOF and translation
/// unit; its unrolled LDLᵀ trials are lighter).
#define FABRICS_LIMITS_TEMPLATES(EXTERN, N) \
  EXTERN template LimitedAcceleration<N> limit_acceleration<N>(const Mat<N, N>&, const Vec<N>&, const Vec<N>&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_LIMITS_TEMPLATES)

}  // namespace fabrics
