/// \file
/// Exact collision checking of the robot's collision spheres against the World and against each
/// other through FCL (with collision_impl.hpp, the only headers that include FCL). Bounding boxes prune the pairs first, so
/// the cost grows with the obstacles near the arm, not with all of them. Units: SI.
#pragma once

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/world/clearance.hpp>
#include <fabrics/world/world.hpp>

#include <array>
#include <memory>
#include <vector>

// FCL's types the class names (collision_impl.hpp includes their definitions).
namespace fcl {
template <typename S>
class CollisionGeometry;
template <typename S>
class Sphere;
}  // namespace fcl

namespace fabrics {

/// What a collision check found.
struct CollisionReport {
  int world_contacts = 0;         ///< sphere–obstacle pairs in contact
  int self_contacts = 0;          ///< self-collision sphere pairs in contact
  int first_sphere = -1;          ///< a colliding sphere (world), −1 if none
  int first_obstacle = -1;        ///< the obstacle it touches
  int first_self_a = -1;          ///< a colliding self pair, −1 if none
  int first_self_b = -1;          ///< its partner
  /// Any contact at all.
  [[nodiscard]] bool any() const { return world_contacts + self_contacts > 0; }
};

/// FCL-backed checker for one robot model; holds its FCL geometry.
template <int N>
class CollisionChecker {
 public:
  /// Builds FCL spheres for every collision sphere of \p model.
  explicit CollisionChecker(const RobotModel<N>& model, const CollisionOptions& options = {});
  /// What it counts.
  [[nodiscard]] const CollisionOptions& options() const { return options_; }

  /// Contacts of the spheres placed by \p kin (after forward_kinematics and sphere_kinematics)
  /// with the obstacles of \p world, but for those of links the obstacle allows
  /// (Obstacle::allowed_contact) and, unless CollisionOptions::base_contacts, of the base. Zero-volume obstacles are skipped by FCL but still tested
  /// analytically (a point or segment touching a sphere counts).
  [[nodiscard]] CollisionReport check_world(const KinematicsData<N>& kin, const World& world) const;

  /// Contacts between the model's self-collision sphere pairs.
  [[nodiscard]] CollisionReport check_self(const KinematicsData<N>& kin) const;

  /// World and self contacts together.
  [[nodiscard]] CollisionReport check(const KinematicsData<N>& kin, const World& world) const;

 private:
  static Eigen::Isometry3d to_fcl(const Eigen::Isometry3d& X) {  // fcl::Transform3d is Eigen::Isometry3d
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = X.linear();
    T.translation() = X.translation();
    return T;
  }
  static std::shared_ptr<fcl::CollisionGeometry<double>> make_geometry(const Obstacle& o);
  /// A run of consecutive self pairs (model order) between links link_a − 1 and link_b − 1.
  struct PairRun {
    int begin, end, link_a, link_b;
  };

  const RobotModel<N>* model_;
  CollisionOptions options_;
  std::vector<std::shared_ptr<fcl::Sphere<double>>> spheres_;
  std::vector<double> radius2_;       // squared sphere radii (the world broad phase)
  std::vector<int> pair_a_, pair_b_;  // the model's self pairs
  std::vector<double> pair_rr2_;      // their squared radius sums (the self broad phase)
  std::vector<PairRun> runs_;         // the self pairs by link pair
  LinkBounds<N> bounds_;                 // the links' bounding spheres (the broad phase's first screen)
  std::array<double, N + 1> reach_{};    // their radii grown by rounding's margin (−1: no spheres)
};

}  // namespace fabrics

// The members' definitions use FCL: header-only they follow here; with fabrics::instantiations
// (FABRICS_EXTERN_TEMPLATES) they are compiled in the library (fabrics/instantiate.hpp includes
// them) and a file that includes this header does not parse FCL.
#ifndef FABRICS_EXTERN_TEMPLATES
#include <fabrics/world/collision_impl.hpp>
#endif

namespace fabrics {

/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_COLLISION_TEMPLATES(EXTERN, N) \
  EXTERN template class CollisionChecker<N>;

FABRICS_EXTERN_COMMON_DOFS(FABRICS_COLLISION_TEMPLATES)

}  // namespace fabrics
