/// \file
/// Finsler energies Lₑ(x, ẋ), homogeneous of degree 2 in ẋ, with their metric
/// Mₑ = ∂²Lₑ/∂ẋ² and force fₑ = (∂²Lₑ/∂ẋ∂x)ẋ − ∂Lₑ/∂x computed analytically.
/// Mₑẍ + fₑ = 0 conserves Hₑ = Lₑ. Units: SI (mass in kg, or kg·m² for joint spaces).
#pragma once

#include <fabrics/core/potentials.hpp>
#include <fabrics/core/spec.hpp>

#include <cmath>
#include <limits>
#include <string>

namespace fabrics {

/// Lₑ, Mₑ and fₑ of an energy at one (x, ẋ).
template <int D>
struct EnergyEval {
  double L = 0.0;  ///< Lₑ(x, ẋ).
  Mat<D, D> M;     ///< Mₑ = ∂²Lₑ/∂ẋ².
  Vec<D> f;        ///< fₑ = (∂²Lₑ/∂ẋ∂x)ẋ − ∂Lₑ/∂x.
};

/// CRTP base of Finsler energies. A derived type implements
/// `void evaluate(const Vec<D>& x, const Vec<D>& xd, EnergyEval<D>& out) const`.
template <class Derived, int D>
class Energy {
 public:
  /// Dimension of the space.
  static constexpr int dim = D;
  /// The derived object.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
  /// Lₑ(x, ẋ).
  [[nodiscard]] double lagrangian(const Vec<D>& x, const Vec<D>& xd) const { return eval(x, xd).L; }
  /// The energy's equation as a spec (Mₑ, fₑ).
  [[nodiscard]] Spec<D> spec(const Vec<D>& x, const Vec<D>& xd) const {
    EnergyEval<D> e = eval(x, xd);
    return Spec<D>{e.M, e.f};
  }
  /// All of Lₑ, Mₑ, fₑ.
  [[nodiscard]] EnergyEval<D> eval(const Vec<D>& x, const Vec<D>& xd) const {
    EnergyEval<D> e;
    derived().evaluate(x, xd, e);
    return e;
  }
};

/// Constant isotropic mass: Lₑ = (m/2)‖ẋ‖², Mₑ = m I, fₑ = 0 (joint-space attractor energy,
/// thesis 3.3.2; it also makes the combined metric full rank).
template <int D>
class IsotropicEnergy : public Energy<IsotropicEnergy<D>, D> {
 public:
  /// \throws Error if mass is not a positive finite number.
  explicit IsotropicEnergy(double mass) : m_(mass) {
    if (!(mass > 0 && std::isfinite(mass))) throw Error("IsotropicEnergy: mass must be positive, got " + std::to_string(mass));
  }
  /// Lₑ, Mₑ, fₑ at (x, ẋ).
  void evaluate(const Vec<D>& /*x*/, const Vec<D>& xd, EnergyEval<D>& out) const {
    out.L = 0.5 * m_ * xd.squaredNorm();
    out.M = m_ * Mat<D, D>::Identity();
    out.f.setZero();
  }
  /// The mass m.
  [[nodiscard]] double mass() const { return m_; }

 private:
  double m_;
};

/// Parameters of a distance-modulated isotropic mass (thesis 3.3.1).
struct TanhMassParams {
  double mass_far = 0.3;    ///< m̲: mass far from the target.
  double mass_near = 2.0;   ///< m̄: mass at the target.
  double sharpness = 10.0;  ///< α (1/m): how fast the mass rises as the target nears.
  double offset = 0.0;      ///< d₀ (m): distance around which the rise happens.
  /// ε (m): the distance is smoothed to √(‖e‖² + ε²) − ε so the mass is C^∞ at the target.
  double smoothing = 1e-3;
};

/// Lₑ = ½ m(d) ‖ẋ‖², d = ‖x − x_d‖, with
/// m(d) = m̲ + (m̄ − m̲) (1 − tanh(α(d − d₀))) / (1 + tanh(α d₀)),
/// rising smoothly from m̲ far away to exactly m̄ at the target (the thesis's form for d₀ = 0).
/// Mₑ = m I, fₑ = ẋ (∇m·ẋ) − ½‖ẋ‖² ∇m.
template <int D>
class TanhMassEnergy : public Energy<TanhMassEnergy<D>, D> {
 public:
  /// \throws Error if a mass is not positive, sharpness or smoothing not positive, or a value not finite.
  explicit TanhMassEnergy(const TanhMassParams& p = {}, const Vec<D>& target = Vec<D>::Zero())
      : p_(p), target_(target) {
    auto ok = [](double v) { return std::isfinite(v) && v > 0; };
    if (!ok(p.mass_far) || !ok(p.mass_near)) throw Error("TanhMassEnergy: mass_far and mass_near must be positive");
    if (!ok(p.sharpness)) throw Error("TanhMassEnergy: sharpness must be positive");
    if (!ok(p.smoothing)) throw Error("TanhMassEnergy: smoothing must be positive");
    if (!std::isfinite(p.offset)) throw Error("TanhMassEnergy: offset must be finite");
  }
  /// Mass m and its derivative dm/dd at smoothed distance d.
  void mass(double d, double& m, double& dm) const {
    const double scale = (p_.mass_near - p_.mass_far) / (1.0 + std::tanh(p_.sharpness * p_.offset));
    const double t = std::tanh(p_.sharpness * (d - p_.offset));
    m = p_.mass_far + scale * (1.0 - t);
    dm = -scale * p_.sharpness * (1.0 - t * t);
  }
  /// Lₑ, Mₑ, fₑ at (x, ẋ).
  void evaluate(const Vec<D>& x, const Vec<D>& xd, EnergyEval<D>& out) const {
    const Vec<D> e = x - target_;
    const double r = std::sqrt(e.squaredNorm() + p_.smoothing * p_.smoothing);
    double m, dm;
    mass(r - p_.smoothing, m, dm);
    const Vec<D> grad_m = (dm / r) * e;  // ∇m = m′(d) ∇d, ∇d = e / r
    const double v2 = xd.squaredNorm();
    out.L = 0.5 * m * v2;
    out.M = m * Mat<D, D>::Identity();
    out.f = grad_m.dot(xd) * xd - 0.5 * v2 * grad_m;
  }
  /// Moves the target x_d.
  void set_target(const Vec<D>& target) { target_ = target; }
  /// The target x_d.
  [[nodiscard]] const Vec<D>& target() const { return target_; }
  /// The parameters.
  [[nodiscard]] const TanhMassParams& params() const { return p_; }

 private:
  TanhMassParams p_;
  Vec<D> target_;
};

/// Directional barrier energy on a scalar distance x (thesis 3.3.3):
/// Lₑ = (k / 2x) s(ẋ) ẋ², s = 1 when approaching (ẋ < 0), 0 otherwise, so the term has zero
/// metric (switches off) while moving away. Mₑ = (k/x) s, fₑ = −k s ẋ² / (2x²).
/// Below the floor x_min (contact, penetration) x is replaced by x_min, where Lₑ no longer depends
/// on x, so fₑ = 0 there: metric and force stay finite for every x ∈ ℝ.
class BarrierEnergy : public Energy<BarrierEnergy, 1> {
 public:
  /// \param gain k (> 0), \param floor x_min (> 0; default 1e-3, as BarrierParams::floor),
  /// \param cutoff x_c (> floor, default ∞): with a finite cutoff the metric is k(1/x − 1/x_c), so
  /// Lₑ falls continuously to 0 at x_c where a term is switched off (no jump in the energy when a
  /// barrier enters or leaves the active set); fₑ is unchanged.
  /// \throws Error on a non-positive or non-finite argument.
  explicit BarrierEnergy(double gain = 1.0, double floor = 1e-3, double cutoff = std::numeric_limits<double>::infinity())
      : k_(gain), floor_(floor), inv_cutoff_(1.0 / cutoff) {
    if (!(gain > 0 && std::isfinite(gain))) throw Error("BarrierEnergy: gain must be positive");
    if (!(floor > 0 && std::isfinite(floor))) throw Error("BarrierEnergy: floor must be positive");
    if (!(cutoff > floor)) throw Error("BarrierEnergy: cutoff must be larger than the floor");
  }
  /// Lₑ, Mₑ, fₑ at (x, ẋ).
  void evaluate(const Vec<1>& x, const Vec<1>& xd, EnergyEval<1>& out) const {
    double L, M, f;
    scalar(x[0], xd[0], L, M, f);
    out.L = L;
    out.M(0, 0) = M;
    out.f[0] = f;
  }
  /// The same on plain doubles.
  void scalar(double x, double xd, double& L, double& M, double& f) const {
    if (!(xd < 0)) {
      L = M = f = 0.0;
      return;
    }
    const double xe = std::max(x, floor_);
    if (!(1.0 / xe > inv_cutoff_)) {  // beyond the cutoff: off
      L = M = f = 0.0;
      return;
    }
    M = k_ * (1.0 / xe - inv_cutoff_);
    L = 0.5 * M * xd * xd;
    f = x > floor_ ? -0.5 * k_ * xd * xd / (xe * xe) : 0.0;
  }
  /// The gain k.
  [[nodiscard]] double gain() const { return k_; }
  /// The floor x_min.
  [[nodiscard]] double floor() const { return floor_; }
  /// 1 / x_c (0 for an infinite cutoff).
  [[nodiscard]] double inv_cutoff() const { return inv_cutoff_; }

 private:
  double k_, floor_, inv_cutoff_;
};

}  // namespace fabrics
