/// \file
/// Obstacle primitives (box, sphere, cylinder, capsule) with a pose and an optional constant twist,
/// and their analytic signed distance: value, closest point, outward normal and Hessian, for any
/// point. Frames: world = robot base frame. Units: m, m/s, rad/s.
#pragma once

#include <cstdint>

#include <fabrics/core/types.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace fabrics {

/// Kind of an obstacle primitive.
enum class ShapeType {
  kBox,       ///< full side lengths `size` (x, y, z) in the obstacle frame
  kSphere,    ///< `radius`
  kCylinder,  ///< `radius`, full `length` along the obstacle's z axis
  kCapsule    ///< `radius`, full `length` of the segment along z (total length + 2·radius)
};

/// Axis-aligned bounding box in the world frame.
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);   ///< minimum corner (m)
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e300);  ///< maximum corner (m)
  /// Squared distance from point \p p to the box (0 inside).
  [[nodiscard]] double squared_distance(const Eigen::Vector3d& p) const {
    return (p - p.cwiseMax(lo).cwiseMin(hi)).squaredNorm();
  }
};

/// Signed distance of a point to an obstacle, with first and second derivatives.
struct PointDistance {
  double distance = 0.0;                               ///< < 0 inside (m)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   ///< ∇d: unit, pointing out of the obstacle
  Eigen::Vector3d closest = Eigen::Vector3d::Zero();   ///< closest surface point (m)
  Eigen::Matrix3d hessian = Eigen::Matrix3d::Zero();   ///< ∇²d (1/m), 0 where d is flat or inside a box
};

/// Signed distance of a moving point with the terms a distance barrier needs (Obstacle::surface).
struct SurfaceQuery {
  double distance = 0.0;                              ///< < 0 inside (m)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< ∇d (world); set only when distance < within
  double curvature = 0.0;                             ///< vᵀ∇²d v (m/s²); set only when distance < within
  bool full = false;                                  ///< true when normal and curvature were set
};

/// An obstacle: primitive, pose of its frame in the world, and constant linear velocity of its
/// origin and angular velocity (both in the world frame).
struct Obstacle {
  ShapeType type = ShapeType::kSphere;                       ///< primitive kind
  Eigen::Vector3d size = Eigen::Vector3d::Zero();            ///< box side lengths (m)
  double radius = 0.0;                                       ///< sphere/cylinder/capsule radius (m)
  double length = 0.0;                                       ///< cylinder/capsule length along z (m)
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();    ///< pose in the world
  Eigen::Vector3d v_WO = Eigen::Vector3d::Zero();            ///< velocity of the origin (m/s)
  Eigen::Vector3d w_WO = Eigen::Vector3d::Zero();            ///< angular velocity (rad/s)
  /// Robot links allowed to touch this obstacle (an allowed-collision entry, e.g. the gripper and
  /// its grasp target): bit k + 1 for the link joint k moves, bit 0 for the base (link −1);
  /// kAllLinks for every link. Pairs of an allowed link are neither repelled nor counted as
  /// collisions. 0 (none) by default.
  std::uint32_t allowed_contact = 0;
  /// Every link may touch the obstacle.
  static constexpr std::uint32_t kAllLinks = 0xffffffffu;

  /// Every field equal (shape, sizes, pose, twist, allowed contacts), exactly.
  [[nodiscard]] bool operator==(const Obstacle& o) const {
    return type == o.type && size == o.size && radius == o.radius && length == o.length && X_WO.matrix() == o.X_WO.matrix() &&
           v_WO == o.v_WO && w_WO == o.w_WO && allowed_contact == o.allowed_contact;
  }
  /// Some field differs.
  [[nodiscard]] bool operator!=(const Obstacle& o) const { return !(*this == o); }

  /// Whether the spheres of link \p link (−1: the base) may touch this obstacle.
  [[nodiscard]] bool allows_contact(int link) const { return link + 1 < 32 && ((allowed_contact >> (link + 1)) & 1u); }
  /// Allows link \p link (−1: the base) to touch this obstacle.
  void allow_contact(int link) {
    if (link < -1 || link + 1 >= 32) throw Error("Obstacle::allow_contact: link " + std::to_string(link) + " out of range");
    allowed_contact |= 1u << (link + 1);
  }

  /// A box of full side lengths \p size at pose \p X_WO.
  static Obstacle box(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WO) {
    Obstacle o;
    o.type = ShapeType::kBox;
    o.size = size;
    o.X_WO = X_WO;
    return o;
  }
  /// A sphere of \p radius centred at \p p_WO.
  static Obstacle sphere(double radius, const Eigen::Vector3d& p_WO) {
    Obstacle o;
    o.type = ShapeType::kSphere;
    o.radius = radius;
    o.X_WO.translation() = p_WO;
    return o;
  }
  /// A cylinder (axis = local z, centred on the origin).
  static Obstacle cylinder(double radius, double length, const Eigen::Isometry3d& X_WO) {
    return swept(ShapeType::kCylinder, radius, length, X_WO);
  }
  /// A capsule (segment along local z of \p length, centred on the origin, swept by \p radius).
  static Obstacle capsule(double radius, double length, const Eigen::Isometry3d& X_WO) {
    return swept(ShapeType::kCapsule, radius, length, X_WO);
  }

  /// Checks sizes, pose and velocities. \throws Error naming \p what (e.g. "obstacle 3") and the field.
  void validate(const std::string& what) const {
    if (!X_WO.matrix().allFinite()) throw Error(what + ": pose is not finite");
    if (!(X_WO.linear().transpose() * X_WO.linear()).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
      throw Error(what + ": pose rotation is not orthonormal");
    if (!v_WO.allFinite() || !w_WO.allFinite()) throw Error(what + ": velocity is not finite");
    switch (type) {
      case ShapeType::kBox:
        if (!size.allFinite() || !(size.minCoeff() >= 0)) throw Error(what + ": box size must be finite and >= 0");
        break;
      case ShapeType::kSphere:
        if (!(radius >= 0 && std::isfinite(radius))) throw Error(what + ": sphere radius must be finite and >= 0");
        break;
      default:
        if (!(radius >= 0 && std::isfinite(radius))) throw Error(what + ": radius must be finite and >= 0");
        if (!(length >= 0 && std::isfinite(length))) throw Error(what + ": length must be finite and >= 0");
    }
  }

  /// Moves the obstacle along its constant twist for \p dt seconds.
  void advance(double dt) {
    X_WO.translation() += v_WO * dt;
    const double angle = w_WO.norm() * dt;
    if (angle > 0) X_WO.linear() = (Eigen::AngleAxisd(angle, w_WO.normalized()) * X_WO.linear()).eval();
  }

  /// Velocity of the obstacle's material point at world point \p p (rigid-body field).
  [[nodiscard]] Eigen::Vector3d velocity_at(const Eigen::Vector3d& p) const {
    return v_WO + w_WO.cross(p - X_WO.translation());
  }
  /// True when it moves.
  [[nodiscard]] bool is_moving() const { return !v_WO.isZero(0) || !w_WO.isZero(0); }

  /// World-frame bounding box.
  [[nodiscard]] Aabb aabb() const {
    Eigen::Vector3d half;
    const Eigen::Matrix3d A = X_WO.linear().cwiseAbs();
    switch (type) {
      case ShapeType::kBox:
        half = A * (0.5 * size);
        break;
      case ShapeType::kSphere:
        half.setConstant(radius);
        break;
      case ShapeType::kCylinder:  // the box around the cylinder's bounding box
        half = A * Eigen::Vector3d(radius, radius, 0.5 * length);
        break;
      case ShapeType::kCapsule:
      default:
        half = A.col(2) * (0.5 * length) + Eigen::Vector3d::Constant(radius);
    }
    return Aabb{X_WO.translation() - half, X_WO.translation() + half};
  }

  /// Signed distance from world point \p p_W to the obstacle, with closest point, normal, Hessian.
  [[nodiscard]] PointDistance distance(const Eigen::Vector3d& p_W) const;

  /// Signed distance alone from world point \p p_W (m, < 0 inside): the value distance() gives, at
  /// a fraction of its cost for boxes and spheres.
  [[nodiscard]] double signed_distance(const Eigen::Vector3d& p_W) const { return local_value(to_local(p_W)); }

  /// What a distance barrier needs of a moving point: the signed distance, and, where it is below
  /// \p within, the outward normal and the curvature term vᵀ∇²d v of the world velocity \p v_W
  /// (the same values distance() gives, without the world-frame closest point and Hessian; a point
  /// beyond \p within costs only signed_distance()).
  [[nodiscard]] SurfaceQuery surface(const Eigen::Vector3d& p_W, const Eigen::Vector3d& v_W,
                                     double within = std::numeric_limits<double>::infinity()) const;
  /// surface() of the point \p p given in the obstacle frame (X_WO⁻¹ p_W), for callers that
  /// transformed a batch of points already; \p v_W and the result's normal stay in the world frame.
  [[nodiscard]] SurfaceQuery surface_local(const Eigen::Vector3d& p, const Eigen::Vector3d& v_W,
                                           double within = std::numeric_limits<double>::infinity()) const;

 private:
  /// World point \p p_W in the obstacle frame.
  Eigen::Vector3d to_local(const Eigen::Vector3d& p_W) const { return X_WO.linear().transpose() * (p_W - X_WO.translation()); }
  /// Signed distance of obstacle-frame point \p p (closed forms for boxes and spheres).
  double local_value(const Eigen::Vector3d& p) const {
    if (type == ShapeType::kBox) {
      const Eigen::Vector3d q = p.cwiseAbs() - 0.5 * size;
      const double qmax = q.maxCoeff();
      return qmax > 0 ? q.cwiseMax(0.0).norm() : qmax;
    }
    if (type == ShapeType::kSphere) return p.norm() - radius;
    return local_distance(p).distance;
  }
  /// Distance, normal, closest point and Hessian of obstacle-frame point \p p, in the obstacle frame.
  PointDistance local_distance(const Eigen::Vector3d& p) const;

  /// A shape of \p radius around a z segment of \p length (cylinder or capsule).
  static Obstacle swept(ShapeType type, double radius, double length, const Eigen::Isometry3d& X_WO) {
    Obstacle o;
    o.type = type;
    o.radius = radius;
    o.length = length;
    o.X_WO = X_WO;
    return o;
  }
};

namespace internal {
inline Eigen::Matrix3d outer(const Eigen::Vector3d& a) { return a * a.transpose(); }
}  // namespace internal

inline PointDistance Obstacle::distance(const Eigen::Vector3d& p_W) const {
  const Eigen::Matrix3d& R = X_WO.linear();
  const PointDistance l = local_distance(to_local(p_W));
  PointDistance out;
  out.distance = l.distance;
  out.normal = R * l.normal;
  out.closest = X_WO * l.closest;
  out.hessian = R * l.hessian * R.transpose();
  return out;
}

inline PointDistance Obstacle::local_distance(const Eigen::Vector3d& p) const {
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  PointDistance out;
  Eigen::Vector3d n, c;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  double d;
  switch (type) {
    case ShapeType::kSphere: {
      const double rho = p.norm();
      n = rho > 1e-12 ? Eigen::Vector3d(p / rho) : Eigen::Vector3d::UnitZ();
      d = rho - radius;
      c = radius * n;
      if (rho > 1e-12) H = (I - internal::outer(n)) / rho;
      break;
    }
    case ShapeType::kCapsule: {
      const double hl = 0.5 * length;
      const Eigen::Vector3d a(0, 0, std::clamp(p.z(), -hl, hl));
      const Eigen::Vector3d e = p - a;
      const double rho = e.norm();
      n = rho > 1e-12 ? Eigen::Vector3d(e / rho) : Eigen::Vector3d::UnitX();
      d = rho - radius;
      c = a + radius * n;
      if (rho > 1e-12) {
        H = I - internal::outer(n);
        if (std::abs(p.z()) < hl) H -= internal::outer(Eigen::Vector3d::UnitZ());
        H /= rho;
      }
      break;
    }
    case ShapeType::kCylinder: {
      const double hl = 0.5 * length;
      const double rho = std::hypot(p.x(), p.y());
      const Eigen::Vector3d radial = rho > 1e-12 ? Eigen::Vector3d(p.x() / rho, p.y() / rho, 0) : Eigen::Vector3d::UnitX();
      const double dr = rho - radius, dz = std::abs(p.z()) - hl;
      const double sz = p.z() >= 0 ? 1.0 : -1.0;
      const Eigen::Matrix3d side = rho > 1e-12 ? Eigen::Matrix3d((I - internal::outer(radial) - internal::outer(Eigen::Vector3d::UnitZ())) / rho)
                                               : Eigen::Matrix3d::Zero();
      if (dr > 0 && dz > 0) {  // nearest the rim
        c = radius * radial + Eigen::Vector3d(0, 0, sz * hl);
        const Eigen::Vector3d diff = p - c;
        d = diff.norm();
        n = diff / d;
        const Eigen::Vector3d t(-radial.y(), radial.x(), 0);
        H = (I - internal::outer(n) - (radius / rho) * internal::outer(t)) / d;
      } else if (dr > dz) {  // side (outside or inside)
        d = dr;
        n = radial;
        c = Eigen::Vector3d(radius * radial.x(), radius * radial.y(), p.z());
        H = side;
      } else {  // cap face (outside or inside)
        d = dz;
        n = Eigen::Vector3d(0, 0, sz);
        c = Eigen::Vector3d(p.x(), p.y(), sz * hl);
      }
      break;
    }
    case ShapeType::kBox:
    default: {
      const Eigen::Vector3d h = 0.5 * size;
      const Eigen::Vector3d q = p.cwiseAbs() - h;
      if (q.maxCoeff() > 0) {
        c = p.cwiseMax(-h).cwiseMin(h);
        const Eigen::Vector3d diff = p - c;
        d = diff.norm();
        n = diff / d;
        int outside = 0;
        H = I - internal::outer(n);
        for (int k = 0; k < 3; ++k) {
          if (q[k] > 0) {
            ++outside;
          } else {
            H -= internal::outer(Eigen::Vector3d::Unit(k));
          }
        }
        if (outside == 1) H.setZero();  // a face: flat
        else H /= d;
      } else {
        int k;
        d = q.maxCoeff(&k);
        n = Eigen::Vector3d::Zero();
        n[k] = p[k] >= 0 ? 1.0 : -1.0;
        c = p;
        c[k] = n[k] * h[k];
      }
      break;
    }
  }
  out.distance = d;
  out.normal = n;
  out.closest = c;
  out.hessian = H;
  return out;
}

inline SurfaceQuery Obstacle::surface(const Eigen::Vector3d& p_W, const Eigen::Vector3d& v_W, double within) const {
  return surface_local(to_local(p_W), v_W, within);
}

inline SurfaceQuery Obstacle::surface_local(const Eigen::Vector3d& p, const Eigen::Vector3d& v_W, double within) const {
  SurfaceQuery out;
  if (type == ShapeType::kBox) {  // local_distance's values without forming the Hessian: vᵀ∇²d v directly
    const Eigen::Vector3d h = 0.5 * size;
    const Eigen::Vector3d q = p.cwiseAbs() - h;
    int k;
    const double qmax = q.maxCoeff(&k);
    if (!(qmax > 0)) {  // inside: the nearest face, flat
      out.distance = qmax;
      if (!(out.distance < within)) return out;
      out.normal = X_WO.linear().col(k) * (p[k] >= 0 ? 1.0 : -1.0);
      out.full = true;
      return out;
    }
    const Eigen::Vector3d diff = p - p.cwiseMax(-h).cwiseMin(h);
    out.distance = diff.norm();
    if (!(out.distance < within)) return out;
    const Eigen::Vector3d n = diff / out.distance;
    const Eigen::Vector3d v = X_WO.linear().transpose() * v_W;
    int outside = 0;
    double along_faces = 0;  // Σ v_k² over the axes the point is within (∇²d removes them)
    for (int a = 0; a < 3; ++a) {
      if (q[a] > 0)
        ++outside;
      else
        along_faces += v[a] * v[a];
    }
    const double nv = n.dot(v);
    out.curvature = outside == 1 ? 0.0 : (v.squaredNorm() - nv * nv - along_faces) / out.distance;  // a face is flat
    out.normal = X_WO.linear() * n;
    out.full = true;
    return out;
  }
  if (within < std::numeric_limits<double>::infinity()) {
    out.distance = local_value(p);
    if (!(out.distance < within)) return out;
  }
  const PointDistance l = local_distance(p);
  const Eigen::Vector3d v = X_WO.linear().transpose() * v_W;
  out.distance = l.distance;
  out.normal = X_WO.linear() * l.normal;
  out.curvature = v.dot(l.hessian * v);
  out.full = true;
  return out;
}

}  // namespace fabrics
