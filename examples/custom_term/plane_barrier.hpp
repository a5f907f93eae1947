/// \file
/// A user-written fabric component, outside the library: a barrier that keeps every collision
/// sphere of the links it names on one side of a plane (a table top, a wall, a safety plane).
/// It is the whole recipe for a new term: parameters with defaults and validation, task states
/// filled from the tick's shared kinematics, a geometry term and a forcing copy (from
/// fabrics::BarrierPairs, batched like the built-in repulsion), the pairs the clearance guard
/// watches, nothing else. Units: SI, robot base frame.
#pragma once

#include <fabrics/components/repulsion.hpp>

#include <limits>

namespace example {

/// Keeps the spheres of links first_link… on the side of the plane nᵀp = offset that n points into.
/// fabrics::BarrierPairs holds the batch, the barrier term and its forcing copy, and decides which
/// pairs carry a term; this type only says what its distances are.
template <int N>
class PlaneBarrier : public fabrics::BarrierPairs<N> {
 public:
  /// Its parameters.
  struct Params {
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< plane normal (normalised), pointing to the free side
    double offset = 0.0;                                ///< plane: nᵀp = offset (m)
    int first_link = 1;                                 ///< spheres of this link and later ones are kept clear (−1: all)
    /// Barrier geometry, forcing and ranges, as for obstacles.
    fabrics::ObstacleRepulsionParams barrier;
  };
  /// update() reads only the tick and this object (ControlParams::reuse_evaluation may reuse the
  /// energy check's evaluation; leave it out for a term that reads data of its own each tick).
  static constexpr bool tick_only = true;

  /// \throws fabrics::Error on a bad parameter.
  PlaneBarrier(const fabrics::RobotModel<N>& model, const Params& p)
      : fabrics::BarrierPairs<N>(p.barrier, "PlaneBarrier::Params::barrier", static_cast<int>(model.spheres.size())),
        p_(checked(p)),
        n_(p.normal.normalized()),
        model_(&model) {}

  /// One pair per sphere: x = nᵀc − offset − r, J = nᵀJ_c, J̇q̇ = nᵀ(J̇q̇)_c.
  void update(const fabrics::TickKinematics<N>& tick) {
    this->clear();
    min_clearance_ = std::numeric_limits<double>::infinity();
    for (int s = 0; s < static_cast<int>(model_->spheres.size()); ++s) {
      if (model_->spheres[s].link < p_.first_link) continue;
      const double x = n_.dot(tick.sphere_center(s)) - p_.offset - model_->spheres[s].radius;
      min_clearance_ = std::min(min_clearance_, x);
      const int row = this->add(x, n_.dot(tick.sphere_velocity(s)), n_.dot(tick.sphere_accel(s)));
      if (row >= 0) tick.project(n_, s, this->row(row));
    }
  }
  /// The clearance guard keeps these pairs clear too.
  [[nodiscard]] const fabrics::PairBatch<N>& guard_pairs() const { return this->pairs(); }
  /// Smallest sphere–plane distance of the last update (m).
  [[nodiscard]] double min_clearance() const { return min_clearance_; }

 private:
  static const Params& checked(const Params& p) {
    if (!p.normal.allFinite() || p.normal.norm() < 1e-9) throw fabrics::Error("PlaneBarrier::Params::normal must be a finite nonzero vector");
    if (!std::isfinite(p.offset)) throw fabrics::Error("PlaneBarrier::Params::offset must be finite");
    return p;
  }

  Params p_;
  Eigen::Vector3d n_;
  const fabrics::RobotModel<N>* model_;
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

}  // namespace example
