/// \file
/// CollisionChecker's members (FCL). Included by collision.hpp in header-only use, and by
/// fabrics/instantiate.hpp where fabrics::instantiations compiles them for N = 6 and 7.
#pragma once

#include <fabrics/world/collision.hpp>

#include <fcl/narrowphase/collision.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/geometry/shape/sphere.h>

namespace fabrics {

// CollisionChecker's members, out of the class so that `extern template` (fabrics/instantiate.hpp) covers them.

template <int N>
CollisionChecker<N>::CollisionChecker(const RobotModel<N>& model, const CollisionOptions& options) : model_(&model), options_(options) {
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
      if (!options_.counts(ob, model_->spheres[s].link)) continue;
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
std::shared_ptr<fcl::CollisionGeometry<double>> CollisionChecker<N>::make_geometry(const Obstacle& o) {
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


}  // namespace fabrics
