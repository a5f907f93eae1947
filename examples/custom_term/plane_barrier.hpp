/// \file
/// A user-written fabric component, outside the library: a barrier that keeps every collision
/// sphere of the links it names on one side of a plane (a table top, a wall, a safety plane).
/// It is the whole recipe for a new term: parameters with defaults and validation, task states
/// filled from the tick's shared kinematics, a geometry term and a forcing copy, the pairs the
/// clearance guard watches, nothing else. PairBatch + BarrierTerm give it the batched evaluation of
/// the built-in repulsion for free. Units: SI, robot base frame.
#pragma once

#include <fabrics/components/repulsion.hpp>

#include <limits>

namespace example {

/// Keeps the spheres of links first_link… on the side of the plane nᵀp = offset that n points into.
template <int N>
class PlaneBarrier {
 public:
  /// Its parameters.
  struct Params {
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< plane normal (normalised), pointing to the free side
    double offset = 0.0;                                ///< plane: nᵀp = offset (m)
    int first_link = 1;                                 ///< spheres of this link and later ones are kept clear (−1: all)
    /// Barrier geometry and forcing, as for obstacles (fabrics::ObstacleRepulsionParams).
    fabrics::ObstacleRepulsionParams barrier;
  };

  /// \throws fabrics::Error on a bad parameter.
  PlaneBarrier(const fabrics::RobotModel<N>& model, const Params& p)
      : p_(checked(p)),
        n_(p.normal.normalized()),
        term_(fabrics::BarrierGeometry(fabrics::BarrierPotential(p.barrier.barrier)),
              fabrics::BarrierEnergy(p.barrier.metric, p.barrier.barrier.floor, p.barrier.activation)),
        forcing_([&] {
          fabrics::BarrierParams f = p.barrier.forcing;
          f.cutoff = std::min(f.cutoff, p.barrier.forcing_range);
          return f;
        }()),
        model_(&model) {
    batch_.reserve(static_cast<int>(model.spheres.size()));
  }

  /// One pair per sphere in range: x = nᵀc − offset − r, J = nᵀJ_c, J̇q̇ = nᵀ(J̇q̇)_c.
  void update(const fabrics::TickKinematics<N>& tick) {
    batch_.clear();
    min_clearance_ = std::numeric_limits<double>::infinity();
    for (int s = 0; s < static_cast<int>(model_->spheres.size()); ++s) {
      if (model_->spheres[s].link < p_.first_link) continue;
      const double x = n_.dot(tick.sphere_center(s)) - p_.offset - model_->spheres[s].radius;
      const double xd = n_.dot(tick.sphere_velocity(s));
      min_clearance_ = std::min(min_clearance_, x);
      if (!(x < p_.barrier.activation) || (!(xd < 0) && !(x < p_.barrier.forcing_range))) continue;
      tick.project(n_, s, batch_.row(batch_.push(x, xd, n_.dot(tick.sphere_accel(s)))));
    }
  }
  /// The barrier, pulled back over every sphere in range.
  [[nodiscard]] auto geometry() const { return fabrics::pull(batch_, term_); }
  /// Its forcing copy.
  [[nodiscard]] auto forcing() const { return fabrics::pull(batch_, forcing_); }
  /// The clearance guard keeps these pairs clear too.
  [[nodiscard]] const fabrics::PairBatch<N>& guard_pairs() const { return batch_; }
  /// Smallest sphere–plane distance of the last update (m).
  [[nodiscard]] double min_clearance() const { return min_clearance_; }

 private:
  static const Params& checked(const Params& p) {
    if (!p.normal.allFinite() || p.normal.norm() < 1e-9) throw fabrics::Error("PlaneBarrier::Params::normal must be a finite nonzero vector");
    if (!std::isfinite(p.offset)) throw fabrics::Error("PlaneBarrier::Params::offset must be finite");
    p.barrier.validate("PlaneBarrier::Params::barrier");
    return p;
  }

  Params p_;
  Eigen::Vector3d n_;
  fabrics::BarrierTerm term_;
  fabrics::BarrierPotential forcing_;
  const fabrics::RobotModel<N>* model_;
  fabrics::PairBatch<N> batch_;
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

}  // namespace example
