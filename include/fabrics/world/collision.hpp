/// \file
/// Exact collision checking of the robot's collision spheres against the World and against each
/// other through FCL (the only header that includes FCL). Bounding boxes prune the pairs first, so
/// the cost grows with the obstacles near the arm, not with all of them. Units: SI.
#pragma once

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/world/world.hpp>

#include <fcl/narrowphase/collision.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>

#include <memory>
#include <vector>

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
  explicit CollisionChecker(const RobotModel<N>& model);

  /// Contacts of the spheres placed by \p kin (after forward_kinematics and sphere_kinematics)
  /// with the obstacles of \p world. Zero-volume obstacles are skipped by FCL but still tested
  /// analytically (a point or segment touching a sphere counts).
  [[nodiscard]] CollisionReport check_world(const KinematicsData<N>& kin, const World& world) const;

  /// Contacts between the model's self-collision sphere pairs.
  [[nodiscard]] CollisionReport check_self(const KinematicsData<N>& kin) const;

  /// World and self contacts together.
  [[nodiscard]] CollisionReport check(const KinematicsData<N>& kin, const World& world) const;

 private:
  static fcl::Transform3d to_fcl(const Eigen::Isometry3d& X) {
    fcl::Transform3d T = fcl::Transform3d::Identity();
    T.linear() = X.linear();
    T.translation() = X.translation();
    return T;
  }
  static std::shared_ptr<fcl::CollisionGeometryd> make_geometry(const Obstacle& o);

  const RobotModel<N>* model_;
  std::vector<std::shared_ptr<fcl::Sphered>> spheres_;
};

// CollisionChecker's members, out of the class so that `extern template` (fabrics/instantiate.hpp) covers them.

template <int N>
CollisionChecker<N>::CollisionChecker(const RobotModel<N>& model) : model_(&model) {
  for (const CollisionSphere& s : model.spheres) spheres_.push_back(std::make_shared<fcl::Sphered>(s.radius));
}

template <int N>
CollisionReport CollisionChecker<N>::check_world(const KinematicsData<N>& kin, const World& world) const {
  CollisionReport rep;
  const int S = static_cast<int>(spheres_.size());
  for (int o = 0; o < world.size(); ++o) {
    const Obstacle& ob = world.obstacles()[o];
    const Aabb box = ob.aabb();
    std::shared_ptr<fcl::CollisionGeometryd> geom;  // made only when a sphere passes the broad phase
    bool made = false;
    const fcl::Transform3d tf_o = to_fcl(ob.X_WO);
    for (int s = 0; s < S; ++s) {
      const Eigen::Vector3d c = kin.sphere_centers.row(s).transpose();
      const double r = model_->spheres[s].radius;
      if (box.squared_distance(c) > r * r) continue;  // broad phase
      if (!made) {
        geom = make_geometry(ob);
        made = true;
      }
      bool hit;
      if (geom) {
        fcl::CollisionRequestd req;
        fcl::CollisionResultd res;
        fcl::Transform3d tf_s = fcl::Transform3d::Identity();
        tf_s.translation() = c;
        hit = fcl::collide(spheres_[s].get(), tf_s, geom.get(), tf_o, req, res) > 0;
      } else {
        hit = ob.signed_distance(c) <= r;
      }
      if (hit) {
        if (rep.world_contacts++ == 0) {
          rep.first_sphere = s;
          rep.first_obstacle = o;
        }
      }
    }
  }
  return rep;
}

template <int N>
CollisionReport CollisionChecker<N>::check_self(const KinematicsData<N>& kin) const {
  CollisionReport rep;
  for (const auto& [a, b] : model_->self_pairs) {
    const Eigen::Vector3d ca = kin.sphere_centers.row(a).transpose(), cb = kin.sphere_centers.row(b).transpose();
    const double rr = model_->spheres[a].radius + model_->spheres[b].radius;
    if ((ca - cb).squaredNorm() > rr * rr) continue;  // broad phase (bounding spheres are exact here)
    fcl::CollisionRequestd req;
    fcl::CollisionResultd res;
    fcl::Transform3d ta = fcl::Transform3d::Identity(), tb = fcl::Transform3d::Identity();
    ta.translation() = ca;
    tb.translation() = cb;
    if (fcl::collide(spheres_[a].get(), ta, spheres_[b].get(), tb, req, res) > 0) {
      if (rep.self_contacts++ == 0) {
        rep.first_self_a = a;
        rep.first_self_b = b;
      }
    }
  }
  return rep;
}

template <int N>
CollisionReport CollisionChecker<N>::check(const KinematicsData<N>& kin, const World& world) const {
  CollisionReport rep = check_world(kin, world);
  const CollisionReport self = check_self(kin);
  rep.self_contacts = self.self_contacts;
  rep.first_self_a = self.first_self_a;
  rep.first_self_b = self.first_self_b;
  return rep;
}

template <int N>
std::shared_ptr<fcl::CollisionGeometryd> CollisionChecker<N>::make_geometry(const Obstacle& o) {
  switch (o.type) {
    case ShapeType::kBox:
      if (o.size.minCoeff() <= 0) return nullptr;
      return std::make_shared<fcl::Boxd>(o.size.x(), o.size.y(), o.size.z());
    case ShapeType::kSphere:
      if (o.radius <= 0) return nullptr;
      return std::make_shared<fcl::Sphered>(o.radius);
    case ShapeType::kCylinder:
      if (o.radius <= 0 || o.length <= 0) return nullptr;
      return std::make_shared<fcl::Cylinderd>(o.radius, o.length);
    case ShapeType::kCapsule:
    default:
      if (o.radius <= 0) return nullptr;
      if (o.length <= 0) return std::make_shared<fcl::Sphered>(o.radius);
      return std::make_shared<fcl::Capsuled>(o.radius, o.length);
  }
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_COLLISION_TEMPLATES(EXTERN, N) \
  EXTERN template class CollisionChecker<N>;

FABRICS_EXTERN_COMMON_DOFS(FABRICS_COLLISION_TEMPLATES)

}  // namespace fabrics
