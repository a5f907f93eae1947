/// \file
/// Eager spec algebra (DESIGN.md "The math"): the value type Spec<D> = (M, f) standing for
/// M x'' + f = 0, its canonical form, pullback, combination, energization, forcing and damping.
/// These functions return values; they are the reference the expression templates
/// (expressions.hpp) are tested against, and convenient outside hot loops.
/// Units: SI; x is whatever the task space measures (m, rad, or a distance in m).
#pragma once

#include <fabrics/core/types.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>

namespace fabrics {

/// Kinetic-energy threshold below which energization leaves the projector term out.
///
/// The projector term Pₑ[g − fₑ] is built from forces that are homogeneous of degree 2 in the
/// velocity, so for ẋᵀMₑẋ ≤ kMinEnergizeKinetic it is of order kMinEnergizeKinetic itself:
/// dropping it there changes the acceleration by a negligible amount and never divides by ~0.
inline constexpr double kMinEnergizeKinetic = 1e-12;

/// A spec (M, f)_X: the second-order system M ẍ + f = 0 in a D-dimensional space.
/// M is symmetric positive semi-definite (it may be singular, e.g. a barrier moving away).
template <int D>
struct Spec {
  Mat<D, D> M;  ///< Metric (inertia) of the spec.
  Vec<D> f;     ///< Force of the spec (natural form: M ẍ + f = 0).

  /// The zero spec (M = 0, f = 0), neutral element of combination.
  static Spec Zero() { return Spec{Mat<D, D>::Zero(), Vec<D>::Zero()}; }

  /// Canonical acceleration π = −M⁺ f (Moore–Penrose pseudo-inverse, so a singular metric gives
  /// the least-norm solution instead of Inf/NaN).
  [[nodiscard]] Vec<D> acceleration() const;

  /// Combination in place: (M, f) += (M₂, f₂).
  Spec& operator+=(const Spec& other) {
    M += other.M;
    f += other.f;
    return *this;
  }
};

/// A spec in canonical form (M, π)ᶜ: ẍ = π with priority metric M.
template <int D>
struct CanonicalSpec {
  Mat<D, D> M;  ///< Priority metric.
  Vec<D> a;     ///< Canonical acceleration π.
};

/// Pseudo-inverse solve x = M⁺ b for symmetric positive semi-definite M. Eigenvalues below
/// 1e-12·max(1, λ_max) are treated as zero.
template <int D>
[[nodiscard]] Vec<D> pinv_solve(const Mat<D, D>& M, const Vec<D>& b) {
  Eigen::SelfAdjointEigenSolver<Mat<D, D>> es(M);
  const Vec<D>& lambda = es.eigenvalues();
  const double tol = 1e-12 * std::max(1.0, lambda.cwiseAbs().maxCoeff());
  Vec<D> y = es.eigenvectors().transpose() * b;
  for (int i = 0; i < y.size(); ++i) y[i] = lambda[i] > tol ? y[i] / lambda[i] : 0.0;
  return es.eigenvectors() * y;
}

template <int D>
Vec<D> Spec<D>::acceleration() const {
  return -pinv_solve<D>(M, f);
}

/// Canonical form of a natural spec: (M, f) ↦ (M, −M⁺f)ᶜ.
template <int D>
[[nodiscard]] CanonicalSpec<D> canonical(const Spec<D>& s) {
  return CanonicalSpec<D>{s.M, s.acceleration()};
}

/// Natural form of a canonical spec: (M, π)ᶜ ↦ (M, −M π).
template <int D>
[[nodiscard]] Spec<D> natural(const CanonicalSpec<D>& c) {
  return Spec<D>{c.M, -c.M * c.a};
}

/// Combination (M₁, f₁) + (M₂, f₂) = (M₁ + M₂, f₁ + f₂). In canonical form this is the
/// metric-weighted average (M₁ + M₂)⁺(M₁π₁ + M₂π₂).
template <int D>
[[nodiscard]] Spec<D> operator+(Spec<D> a, const Spec<D>& b) {
  a += b;
  return a;
}

/// Pullback through a task map x = φ(q) with Jacobian J = ∂φ/∂q (D×N) and curvature term J̇q̇:
/// pull_φ (M, f)_X = (Jᵀ M J, Jᵀ (f + M J̇q̇))_Q, from ẍ = J q̈ + J̇ q̇.
template <int D, class DerivedJ, class DerivedV>
[[nodiscard]] Spec<DerivedJ::ColsAtCompileTime> pullback(const Spec<D>& s,
                                                          const Eigen::MatrixBase<DerivedJ>& J,
                                                          const Eigen::MatrixBase<DerivedV>& Jdot_qdot) {
  constexpr int N = DerivedJ::ColsAtCompileTime;
  static_assert(DerivedJ::RowsAtCompileTime == D, "pullback: J must have D rows");
  const Mat<D, N> MJ = s.M * J;
  return Spec<N>{J.transpose() * MJ, J.transpose() * (s.f + s.M * Jdot_qdot)};
}

/// Energy-preserving projector Pₑ v = v − Mₑẋ (ẋᵀv)/(ẋᵀMₑẋ); it satisfies ẋᵀ Pₑ v = 0.
/// Below kinetic energy \p min_kinetic (ẋᵀMₑẋ ≤ min_kinetic) it returns 0 (see kMinEnergizeKinetic).
template <int D>
[[nodiscard]] Vec<D> energy_projector(const Mat<D, D>& Me, const Vec<D>& xd, const Vec<D>& v,
                                      double min_kinetic = kMinEnergizeKinetic) {
  const Vec<D> Mxd = Me * xd;
  const double kinetic = xd.dot(Mxd);
  if (!(kinetic > min_kinetic)) return Vec<D>::Zero(v.size());
  return v - Mxd * (xd.dot(v) / kinetic);
}

/// Energization: energize_Lₑ of a geometry written with the energy's metric, (Mₑ, g), with the
/// energy's own spec (Mₑ, fₑ) at velocity ẋ:  (Mₑ, fₑ + Pₑ[g − fₑ]).
/// For a task-space geometry (I, h₂) pass g = Mₑ h₂. The result conserves Lₑ (ẋᵀ of the
/// added term is zero). Below \p min_kinetic the projector term is 0 and the result is (Mₑ, fₑ).
/// \p alpha_out, when given, receives α = −(ẋᵀMₑẋ)⁻¹ ẋᵀ[g − fₑ] (0 below the threshold).
template <int D>
[[nodiscard]] Spec<D> energize(const Spec<D>& geometry, const Spec<D>& energy, const Vec<D>& xd,
                               double min_kinetic = kMinEnergizeKinetic, double* alpha_out = nullptr) {
  const Vec<D> Mxd = energy.M * xd;
  const double kinetic = xd.dot(Mxd);
  Spec<D> out{energy.M, energy.f};
  double alpha = 0.0;
  if (kinetic > min_kinetic) {
    alpha = -xd.dot(geometry.f - energy.f) / kinetic;
    out.f = geometry.f + alpha * Mxd;  // = fₑ + Pₑ[g − fₑ]
  }
  if (alpha_out) *alpha_out = alpha;
  return out;
}

/// Forcing by a potential: (M, f) ↦ (M, f + ∂ψ), i.e. M ẍ + f = −∂ψ.
template <int D>
[[nodiscard]] Spec<D> force(Spec<D> s, const Vec<D>& grad_psi) {
  s.f += grad_psi;
  return s;
}

/// Damping: (M, f) ↦ (M, f + B ẋ), i.e. M ẍ + f = −B ẋ, with B symmetric positive definite.
template <int D>
[[nodiscard]] Spec<D> damp(Spec<D> s, const Mat<D, D>& B, const Vec<D>& xd) {
  s.f += B * xd;
  return s;
}

}  // namespace fabrics
