/// \file
/// Potentials ψ(x) used by geometry generators and by forcing terms: a common CRTP base,
/// the log-cosh attractor and the distance barrier of thesis section 3.3. Units: SI.
#pragma once

#include <fabrics/core/types.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fabrics {

namespace internal {
/// log(cosh(y)) without overflow for large |y|.
inline double log_cosh(double y) {
  const double a = std::abs(y);
  return a + std::log1p(std::exp(-2.0 * a)) - std::log(2.0);
}
/// 1/(1 + e⁻ᶻ) without overflow.
inline double sigmoid(double z) {
  if (z >= 0) return 1.0 / (1.0 + std::exp(-z));
  const double e = std::exp(z);
  return e / (1.0 + e);
}
}  // namespace internal

/// CRTP base of potentials ψ: ℝᴰ → ℝ. A derived type implements
/// `void evaluate(const Vec<D>& x, double& psi, Vec<D>& grad) const` (value and gradient ∂ψ/∂x).
/// Users derive their own potentials from it; everything else in the library takes any such type.
template <class Derived, int D>
class Potential {
 public:
  /// Dimension of the space the potential lives in.
  static constexpr int dim = D;

  /// ψ(x).
  [[nodiscard]] double value(const Vec<D>& x) const {
    double psi;
    Vec<D> g;
    derived().evaluate(x, psi, g);
    return psi;
  }
  /// ∂ψ/∂x.
  [[nodiscard]] Vec<D> gradient(const Vec<D>& x) const {
    Vec<D> g;
    derived().evaluate_gradient(x, g);
    return g;
  }
  /// ∂ψ/∂x alone into \p grad; derived types override it when the value costs extra work
  /// (geometries need only the gradient).
  void evaluate_gradient(const Vec<D>& x, Vec<D>& grad) const {
    double psi;
    derived().evaluate(x, psi, grad);
  }
  /// The derived object.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
};

/// Log-cosh attractor ψ(x) = k log cosh(α ‖x − x_d‖) (thesis 3.3.1/3.3.2).
/// Quadratic (½kα²‖x − x_d‖²) near the target, linear with slope kα far away, so its gradient is
/// bounded by kα: a far goal does not produce huge accelerations. Smooth at x = x_d (the
/// gradient kα tanh(αd)/d · (x − x_d) is evaluated by its limit kα²(x − x_d) for d < 1e-9).
template <int D>
class LogCoshPotential : public Potential<LogCoshPotential<D>, D> {
 public:
  /// \param gain k (≥ 0; 0 switches the term off), \param sharpness α in 1/(unit of x) (> 0),
  /// \param target x_d. \throws Error if gain is negative or sharpness not positive, or either is not finite.
  LogCoshPotential(double gain, double sharpness, const Vec<D>& target = Vec<D>::Zero())
      : k_(gain), alpha_(sharpness), target_(target) {
    if (!(gain >= 0 && std::isfinite(gain))) throw Error("LogCoshPotential: gain must be >= 0, got " + std::to_string(gain));
    if (!(sharpness > 0 && std::isfinite(sharpness)))
      throw Error("LogCoshPotential: sharpness must be positive, got " + std::to_string(sharpness));
  }
  /// Value and gradient at x.
  void evaluate(const Vec<D>& x, double& psi, Vec<D>& grad) const {
    const Vec<D> e = x - target_;
    const double d = e.norm();
    psi = k_ * internal::log_cosh(alpha_ * d);
    const double s = d > 1e-9 ? std::tanh(alpha_ * d) / d : alpha_;
    grad = (k_ * alpha_ * s) * e;
  }
  /// Gradient alone (no log-cosh evaluation).
  void evaluate_gradient(const Vec<D>& x, Vec<D>& grad) const {
    const Vec<D> e = x - target_;
    const double d = e.norm();
    const double s = d > 1e-9 ? std::tanh(alpha_ * d) / d : alpha_;
    grad = (k_ * alpha_ * s) * e;
  }
  /// Moves the minimum to \p target.
  void set_target(const Vec<D>& target) { target_ = target; }
  /// Sets the gain k (≥ 0; 0 switches the term off). \throws Error if negative or not finite.
  void set_gain(double gain) {
    if (!(gain >= 0 && std::isfinite(gain))) throw Error("LogCoshPotential: gain must be >= 0, got " + std::to_string(gain));
    k_ = gain;
  }
  /// The minimum x_d.
  [[nodiscard]] const Vec<D>& target() const { return target_; }
  /// Gain k.
  [[nodiscard]] double gain() const { return k_; }
  /// Sharpness α.
  [[nodiscard]] double sharpness() const { return alpha_; }

 private:
  double k_, alpha_;
  Vec<D> target_;
};

/// Parameters of the distance barrier ψ(x) = k_b/x + (k_r/α) log(1 + e^{−α(x − x₀)})
/// (thesis 3.3.3); x is a signed distance to the barrier.
struct BarrierParams {
  double barrier_gain = 1.0;   ///< k_b: strength of the 1/x wall.
  double relu_gain = 0.0;      ///< k_r: slope of the soft-ReLU ramp far from the wall.
  double sharpness = 20.0;     ///< α (1/unit of x): how sharply the ramp switches off past x₀.
  double offset = 0.0;         ///< x₀: distance at which the ramp switches off.
  /// Floor x_min (> 0): below it ψ continues as its tangent line at x_min, so ψ and ψ′ stay finite
  /// (and keep pushing outward) at contact and in penetration (x ≤ 0). 1e-3 by default: a
  /// millimetre in metres, or a milliradian for joint limits.
  double floor = 1e-3;
  /// Cutoff x_c (default ∞): with a finite cutoff ψ is shifted by −ψ(x_c) and is 0 (with zero
  /// gradient) beyond x_c, so it is continuous where a term enters or leaves the active set.
  double cutoff = std::numeric_limits<double>::infinity();
};

/// The thesis's distance barrier on a scalar distance x. Continuous and C¹ for every x ∈ ℝ.
class BarrierPotential : public Potential<BarrierPotential, 1> {
 public:
  /// \throws Error if a gain is negative, sharpness or floor not positive, or a value not finite.
  explicit BarrierPotential(const BarrierParams& p = {}) : p_(p) {
    auto bad = [](double v) { return !std::isfinite(v); };
    if (bad(p.barrier_gain) || p.barrier_gain < 0) throw Error("BarrierPotential: barrier_gain must be >= 0");
    if (bad(p.relu_gain) || p.relu_gain < 0) throw Error("BarrierPotential: relu_gain must be >= 0");
    if (bad(p.sharpness) || !(p.sharpness > 0)) throw Error("BarrierPotential: sharpness must be > 0");
    if (bad(p.offset)) throw Error("BarrierPotential: offset must be finite");
    if (bad(p.floor) || !(p.floor > 0)) throw Error("BarrierPotential: floor must be > 0");
    if (!(p.cutoff > p.floor)) throw Error("BarrierPotential: cutoff must be larger than the floor");
    if (std::isfinite(p.cutoff)) {
      double d;
      raw(p.cutoff, psi_cutoff_, d);
    }
  }
  /// ψ and ψ′ at the scalar distance x (as a 1-vector).
  void evaluate(const Vec<1>& xv, double& psi, Vec<1>& grad) const {
    double d;
    scalar(xv[0], psi, d);
    grad[0] = d;
  }
  /// ψ′ alone.
  void evaluate_gradient(const Vec<1>& xv, Vec<1>& grad) const { grad[0] = derivative(xv[0]); }
  /// ψ(x) and ψ′(x) on a plain double.
  void scalar(double x, double& psi, double& dpsi) const {
    if (!(x < p_.cutoff)) {
      psi = dpsi = 0.0;
      return;
    }
    raw(x, psi, dpsi);
    psi -= psi_cutoff_;
  }
  /// ψ′(x) on a plain double (constant ψ′(x_min) below the floor, 0 beyond the cutoff).
  [[nodiscard]] double derivative(double x) const { return x < p_.cutoff ? raw_derivative(x) : 0.0; }
  /// The parameters.
  [[nodiscard]] const BarrierParams& params() const { return p_; }
  /// ψ of the unshifted barrier at the cutoff (subtracted so ψ(x_c) = 0; 0 for an infinite cutoff).
  [[nodiscard]] double cutoff_value() const { return psi_cutoff_; }

 private:
  void raw(double x, double& psi, double& dpsi) const {
    const double xe = std::max(x, p_.floor);
    psi = p_.barrier_gain / xe;
    dpsi = -p_.barrier_gain / (xe * xe);
    if (p_.relu_gain != 0.0) {  // softplus(z) and sigmoid(z) from one exponential
      const double z = -p_.sharpness * (xe - p_.offset);
      const double e = std::exp(-std::abs(z));
      psi += (p_.relu_gain / p_.sharpness) * (std::max(z, 0.0) + std::log1p(e));
      dpsi -= p_.relu_gain * (z >= 0 ? 1.0 / (1.0 + e) : e / (1.0 + e));
    }
    if (x < p_.floor) psi += dpsi * (x - p_.floor);  // tangent-line continuation
  }
  double raw_derivative(double x) const {
    const double xe = std::max(x, p_.floor);
    double d = -p_.barrier_gain / (xe * xe);
    if (p_.relu_gain != 0.0) d -= p_.relu_gain * internal::sigmoid(-p_.sharpness * (xe - p_.offset));
    return d;
  }

  BarrierParams p_;
  double psi_cutoff_ = 0.0;
};

}  // namespace fabrics
