/// \file
/// Clearances of the robot's collision spheres, placed by a kinematics pass, to the world's
/// obstacles and to each other (analytic distances; FCL-free, see collision.hpp for the exact
/// checks of URDF shapes). Units: m.
#pragma once

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/world.hpp>

#include <algorithm>
#include <limits>

namespace fabrics {

/// What counts as a contact with the world (CollisionChecker, sphere_clearance).
struct CollisionOptions {
  /// Count the spheres no joint moves (the base's, link −1). Off by default: a robot mounted on a
  /// table or plate touches it from the first instant, and nothing the motion does changes that
  /// (README "Reaching goals near obstacles"). Obstacle::allowed_contact excludes other links,
  /// obstacle by obstacle.
  bool base_contacts = false;
  /// Whether contacts of link \p link's spheres (−1: the base) with \p o count.
  [[nodiscard]] bool counts(const Obstacle& o, int link) const { return (link >= 0 || base_contacts) && !o.allows_contact(link); }
};

/// Smallest distance (m) between the robot's collision spheres placed by \p kin (sphere_kinematics)
/// and the obstacles of \p world; +∞ for an empty world (as ComponentStats::min_clearance). The
/// pairs \p options and Obstacle::allowed_contact exclude are not measured.
template <int N>
double sphere_clearance(const RobotModel<N>& model, const KinematicsData<N>& kin, const World& world, const CollisionOptions& options = {}) {
  double best = std::numeric_limits<double>::infinity();
  for (const Obstacle& o : world.obstacles())
    for (int s = 0; s < kin.sphere_centers.rows(); ++s) {
      if (!options.counts(o, model.spheres[s].link)) continue;
      best = std::min(best, o.signed_distance(Eigen::Vector3d(kin.sphere_centers.row(s).transpose())) - model.spheres[s].radius);
    }
  return best;
}

/// True when the two spheres of any of the model's self-collision pairs overlap at \p kin.
template <int N>
bool self_spheres_overlap(const RobotModel<N>& model, const KinematicsData<N>& kin) {
  for (const auto& [a, b] : model.self_pairs) {
    const double rr = model.spheres[a].radius + model.spheres[b].radius;
    if ((kin.sphere_centers.row(a) - kin.sphere_centers.row(b)).squaredNorm() < rr * rr) return true;
  }
  return false;
}

}  // namespace fabrics
