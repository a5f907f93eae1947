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

#include <algorithm>

namespace fabrics {

// CollisionChecker's members, out of the class so that `extern template` (fabrics/instantiate.hpp) covers them.

template <int N>
CollisionChecker<N>::CollisionChecker(const RobotModel<N>& model, const CollisionOptions& options)
    : model_(&model), options_(options), bounds_(model) {
  const int S = static_cast<int>(model.spheres.size());
  for (const CollisionSphere& s : model.spheres) {
    if (s.link < -1 || s.link >= N) throw Error("CollisionChecker: sphere " + std::to_string(spheres_.size()) + " names no link");
    spheres_.push_back(std::make_shared<fcl::Sphered>(s.radius));
    radius2_.push_back(s.radius * s.radius);
  }
  for (double& r : reach_) r = -1.0;
  for (int k = 0; k <= N; ++k)  // the link screens' radii, grown so that rounding cannot drop a pair
    if (bounds_.radius[static_cast<size_t>(k)] >= 0) reach_[static_cast<size_t>(k)] = bounds_.radius[static_cast<size_t>(k)] * (1 + 1e-12) + 1e-9;
  // the self pairs, in model order, as runs of one link pair each
  for (const auto& [a, b] : model.self_pairs) {
    if (a < 0 || b < 0 || a >= S || b >= S) throw Error("CollisionChecker: self pair (" + std::to_string(a) + ", " + std::to_string(b) + ") names no sphere");
    const double rr = model.spheres[a].radius + model.spheres[b].radius;
    const int la = model.spheres[a].link + 1, lb = model.spheres[b].link + 1;
    if (runs_.empty() || runs_.back().link_a != la || runs_.back().link_b != lb)
      runs_.push_back({static_cast<int>(pair_a_.size()), static_cast<int>(pair_a_.size()), la, lb});
    ++runs_.back().end;
    pair_a_.push_back(a);
    pair_b_.push_back(b);
    pair_rr2_.push_back(rr * rr);
  }
}

template <int N>
CollisionReport CollisionChecker<N>::check_world(const KinematicsData<N>& kin, const World& world) const {
  CollisionReport rep;
  const double *cx = kin.sphere_centers.col(0).data(), *cy = kin.sphere_centers.col(1).data(), *cz = kin.sphere_centers.col(2).data();
  const double* r2 = radius2_.data();
  std::array<Eigen::Vector3d, N + 1> centers;
  bounds_.world_centers(kin, centers);
  for (int o = 0; o < world.size(); ++o) {
    const Obstacle& ob = world.obstacles()[o];
    const Aabb box = ob.aabb();
    std::shared_ptr<fcl::CollisionGeometryd> geom;  // made (with its pose) only when a sphere passes the broad phase
    fcl::Transform3d tf_o;
    bool made = false;
    const double lx = box.lo.x(), ly = box.lo.y(), lz = box.lo.z(), hx = box.hi.x(), hy = box.hi.y(), hz = box.hi.z();
    for (int k = 0; k <= N; ++k) {
      // broad phase: the link's bounding sphere, then its spheres against the obstacle's bounding box
      const double R = reach_[static_cast<size_t>(k)];
      if (R < 0 || !options_.counts(ob, k - 1) || box.squared_distance(centers[static_cast<size_t>(k)]) > R * R) continue;
      const int end = kin.link_begin[static_cast<size_t>(k + 1)];  // the link's spheres (sorted by link: RobotModel::validate)
      for (int s = kin.link_begin[static_cast<size_t>(k)];; ++s) {
        for (; s < end; ++s) {  // a tight scan over the centres' columns to the next sphere within reach
          const double ex = cx[s] - std::min(std::max(cx[s], lx), hx);
          const double ey = cy[s] - std::min(std::max(cy[s], ly), hy);
          const double ez = cz[s] - std::min(std::max(cz[s], lz), hz);
          if (!(ex * ex + ey * ey + ez * ez > r2[s])) break;
        }
        if (s == end) break;
        const Eigen::Vector3d c(cx[s], cy[s], cz[s]);
        if (!made) {
          geom = make_geometry(ob);
          tf_o = to_fcl(ob.X_WO);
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
          hit = ob.signed_distance(c) <= model_->spheres[s].radius;
        }
        if (hit && rep.world_contacts++ == 0) {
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
  const double *cx = kin.sphere_centers.col(0).data(), *cy = kin.sphere_centers.col(1).data(), *cz = kin.sphere_centers.col(2).data();
  const int *pa = pair_a_.data(), *pb = pair_b_.data();
  const double* rr2 = pair_rr2_.data();
  std::array<Eigen::Vector3d, N + 1> centers;
  bounds_.world_centers(kin, centers);
  for (const PairRun& run : runs_) {
    // broad phase: the two links' bounding spheres, then the pairs' own (exact here)
    const double R = reach_[static_cast<size_t>(run.link_a)] + reach_[static_cast<size_t>(run.link_b)];
    if ((centers[static_cast<size_t>(run.link_a)] - centers[static_cast<size_t>(run.link_b)]).squaredNorm() > R * R) continue;
    for (int i = run.begin;; ++i) {
      for (; i < run.end; ++i) {  // a tight scan over the centres' columns to the next pair within reach
        const int a = pa[i], b = pb[i];
        const double dx = cx[a] - cx[b], dy = cy[a] - cy[b], dz = cz[a] - cz[b];
        if (!(dx * dx + dy * dy + dz * dz > rr2[i])) break;
      }
      if (i == run.end) break;
      const int a = pa[i], b = pb[i];
      fcl::CollisionRequestd req;
      fcl::CollisionResultd res;
      fcl::Transform3d ta = fcl::Transform3d::Identity(), tb = fcl::Transform3d::Identity();
      ta.translation() = Eigen::Vector3d(cx[a], cy[a], cz[a]);
      tb.translation() = Eigen::Vector3d(cx[b], cy[b], cz[b]);
      if (fcl::collide(spheres_[a].get(), ta, spheres_[b].get(), tb, req, res) > 0 && rep.self_contacts++ == 0) {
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
