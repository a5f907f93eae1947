/// \file
/// Geometry generators h₂(x, ẋ), homogeneous of degree 2 in ẋ: ẍ + h₂(x, ẋ) = 0 is path
/// consistent (the same path at every speed). Units: SI.
#pragma once

#include <fabrics/core/potentials.hpp>

namespace fabrics {

/// CRTP base of geometry generators. A derived type implements
/// `Vec<D> h2(const Vec<D>& x, const Vec<D>& xd) const`, which must satisfy h₂(x, λẋ) = λ²h₂(x, ẋ)
/// for λ > 0.
template <class Derived, int D>
class Geometry {
 public:
  /// Dimension of the task space.
  static constexpr int dim = D;
  /// The derived object.
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
  /// The geometry's acceleration ẍ = −h₂(x, ẋ).
  [[nodiscard]] Vec<D> acceleration(const Vec<D>& x, const Vec<D>& xd) const { return -derived().h2(x, xd); }
};

/// The potential-following geometry ẍ = −‖ẋ‖² ∂ψ(x) (thesis 3.3): with a LogCoshPotential it is
/// the attractor geometry, with a BarrierPotential (D = 1) the barrier geometry −ẋ²ψ′(x).
template <class Pot>
class PotentialGeometry : public Geometry<PotentialGeometry<Pot>, Pot::dim> {
 public:
  /// Dimension of the task space.
  static constexpr int D = Pot::dim;
  /// Wraps a potential (copied).
  explicit PotentialGeometry(const Pot& potential) : potential_(potential) {}
  /// h₂ = ‖ẋ‖² ∂ψ(x).
  [[nodiscard]] Vec<D> h2(const Vec<D>& x, const Vec<D>& xd) const {
    Vec<D> g;
    potential_.evaluate_gradient(x, g);
    return xd.squaredNorm() * g;
  }
  /// The potential (mutable, e.g. to move an attractor's target).
  Pot& potential() { return potential_; }
  /// The potential.
  const Pot& potential() const { return potential_; }

 private:
  Pot potential_;
};

/// Attractor geometry −‖ẋ‖²∂ψ with the log-cosh potential (thesis 3.3.1, 3.3.2).
template <int D>
using AttractorGeometry = PotentialGeometry<LogCoshPotential<D>>;

/// Barrier geometry −ẋ²ψ′(x) on a scalar distance (thesis 3.3.3).
using BarrierGeometry = PotentialGeometry<BarrierPotential>;

}  // namespace fabrics
