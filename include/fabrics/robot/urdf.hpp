/// \file
/// URDF loading into a compile-time RobotModel<N> (with urdf_impl.hpp, the only headers that include urdfdom).
///
/// The serial chain from `base_link` to `tip_link` gives the N moving joints. Fixed joints are
/// folded into the next joint's origin; every link that is not on the chain (the tip's fixed
/// children such as a hand and its TCP, fingers, sensors, side branches) is rigidly attached to its
/// nearest chain ancestor, with any movable joint on the way held at a given position (mimic
/// joints follow their leader). Such links become named frames, and their inertia is merged into
/// the link they are attached to. Inertials are moved into link frames (com + rotated tensor).
/// URDF carries no gravity, acceleration or jerk limits: they come from UrdfOptions.
/// Collision spheres come from a sidecar file (see sphere_file.hpp) or are generated from the
/// URDF's collision shapes (sphere, cylinder, box, STL mesh vertices; see sphere_cover.hpp).
/// Units: SI.
#pragma once

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>

#include <map>
#include <string>
#include <vector>

namespace fabrics {

/// Choices a URDF does not carry.
struct UrdfOptions {
  /// Sidecar sphere file; empty: generate spheres from the URDF's collision shapes.
  std::string spheres_file;
  /// Positions of movable joints that are not on the chain (e.g. {"panda_finger_joint1", 0.04});
  /// a joint not listed sits at 0 clamped into its limits, a mimic joint follows its leader.
  std::map<std::string, double> fixed_joint_positions;
  /// Acceleration limits per chain joint (rad/s² or m/s²); missing joints get default_acceleration.
  std::map<std::string, double> acceleration_limits;
  /// Jerk limits per chain joint (rad/s³ or m/s³); missing joints get default_jerk.
  std::map<std::string, double> jerk_limits;
  /// 10 rad/s²: below every published limit of common 6–7 DOF arms (Franka's smallest is 7.5
  /// rad/s² on joint 2 — set per joint when known), so a default never overdrives a real robot badly.
  double default_acceleration = 10.0;
  /// 5000 rad/s³: half of Franka's largest and the order of its smaller published jerk limits.
  double default_jerk = 5000.0;
  /// Gravity in the base frame (m/s²); URDF carries none.
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};
  /// When spheres are generated from collision meshes: skip a mesh file that cannot be found
  /// instead of refusing the model.
  bool ignore_missing_meshes = false;
  /// Self pairs closer than this (m) at the neutral pose (0 clamped into the limits) are dropped
  /// (see prune_self_pairs).
  double self_pair_neutral_clearance = 0.03;
  /// Self pairs that never come within 0.1 m in this many seeded random configurations are dropped
  /// (see prune_unreachable_self_pairs); 0 keeps them all.
  int self_pair_samples = 2000;
  /// Sphere pairs on links at least this far apart in the chain are checked for self-collision.
  int self_collision_link_gap = 2;
  /// Most collision spheres a model may have (from the sphere file or generated from the collision
  /// shapes). Every later cost grows with it — the self pairs with its square — and real arms need
  /// tens to a few hundred (Panda 59, UR5e 46), so a shape that would need more (a link tens of
  /// metres long, a box a micrometre thin) is refused, naming the link, before it is covered.
  int max_spheres = 1024;
};

namespace internal {

/// A movable chain joint and its link as read from a URDF: the DOF-independent part of joint i of a
/// RobotModel (field meanings and units as there).
struct UrdfJoint {
  std::string name;                                          ///< joint name
  std::string link;                                          ///< its child link
  JointType type = JointType::kRevolute;                     ///< kind
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  ///< pose in the parent link frame at q = 0
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           ///< unit axis in its own frame
  double q_min = 0, q_max = 0;                               ///< position limits (±∞ for continuous)
  double qd_max = 0, qdd_max = 0, qddd_max = 0, tau_max = 0;  ///< velocity, acceleration, jerk, effort limits
  double damping = 0, friction = 0;                          ///< viscous damping, Coulomb friction
  Inertia inertia;                                           ///< the link's mass properties, fixed children folded in
};

/// A URDF chain read into a runtime description: everything load_urdf<N> needs, in DOF-independent
/// containers, so the parse, the checks, the folding of fixed links and the sphere generation are
/// compiled once (read_urdf) and only the copy into RobotModel<N> is templated.
struct UrdfDescription {
  std::string name;                      ///< robot name
  std::vector<UrdfJoint> joints;         ///< movable chain joints, base to tip
  Inertia base_inertia;                  ///< mass properties of the base
  std::vector<Frame> frames;             ///< every named frame: base, links, folded fixed children
  std::vector<CollisionSphere> spheres;  ///< collision spheres, sorted by link (base first)
};

/// Reads the chain base_link → tip_link of the URDF at \p path, which must have \p dof movable
/// joints. \throws Error as load_urdf.
FABRICS_COMPILED UrdfDescription read_urdf(const std::string& path, const std::string& base_link, const std::string& tip_link,
                                 const UrdfOptions& options, int dof);
}  // namespace internal

/// Loads the chain base_link → tip_link of the URDF at \p path as a RobotModel<N>.
/// \throws Error naming the file and the culprit when the file is missing or unparsable, a link is
/// unknown, the tip is not below the base, the chain has a number of movable joints other than N
/// (the message says how many), a chain joint is floating or planar, a revolute joint has no
/// limits, a velocity or effort limit is missing or not positive, an inertia is not positive
/// definite, or the sphere sidecar is malformed or names an unknown link.
template <int N>
RobotModel<N> load_urdf(const std::string& path, const std::string& base_link, const std::string& tip_link,
                        const UrdfOptions& options) {
  internal::UrdfDescription d = internal::read_urdf(path, base_link, tip_link, options, N);
  RobotModel<N> m;
  m.name = std::move(d.name);
  m.base_link = base_link;
  m.gravity = options.gravity;
  for (int i = 0; i < N; ++i) {
    const internal::UrdfJoint& j = d.joints[i];
    m.joint_names[i] = j.name;
    m.link_names[i] = j.link;
    m.joint_types[i] = j.type;
    m.joint_origins[i] = j.origin;
    m.joint_axes[i] = j.axis;
    m.q_min[i] = j.q_min;
    m.q_max[i] = j.q_max;
    m.qd_max[i] = j.qd_max;
    m.qdd_max[i] = j.qdd_max;
    m.qddd_max[i] = j.qddd_max;
    m.tau_max[i] = j.tau_max;
    m.damping[i] = j.damping;
    m.friction[i] = j.friction;
    m.link_inertias[i] = j.inertia;
    m.q_neutral[i] = std::isfinite(j.q_min) && std::isfinite(j.q_max) ? std::min(std::max(0.0, j.q_min), j.q_max) : 0.0;
  }
  m.base_inertia = d.base_inertia;
  m.frames = std::move(d.frames);
  m.tip_frame = m.frame_index(tip_link);
  m.spheres = std::move(d.spheres);
  m.validate();
  m.make_default_self_pairs(options.self_collision_link_gap);
  prune_self_pairs(m, m.q_neutral, options.self_pair_neutral_clearance);
  if (options.self_pair_samples > 0) prune_unreachable_self_pairs(m, options.self_pair_samples, 0.1, 1);
  return m;
}

/// load_urdf with default UrdfOptions: gravity (0, 0, −9.81) m/s² in the base frame, spheres
/// generated from the collision shapes, off-chain joints at 0 (clamped into their limits).
template <int N>
RobotModel<N> load_urdf(const std::string& path, const std::string& base_link, const std::string& tip_link) {
  return load_urdf<N>(path, base_link, tip_link, UrdfOptions{});
}

/// Number of movable joints (revolute, continuous, prismatic) on the chain base_link → tip_link of
/// the URDF at \p path: the N to instantiate load_urdf with. \throws Error as load_urdf for the file,
/// the links and the chain's joint types.
FABRICS_COMPILED int urdf_chain_dof(const std::string& path, const std::string& base_link, const std::string& tip_link);

/// Loads the URDF chain with the DOF it has (urdf_chain_dof: 6 or 7, the DOFs this library
/// instantiates) and calls \p f with the RobotModel<6> or RobotModel<7>; returns what f returns (both
/// instantiations must return the same type). \throws Error for another DOF, or as load_urdf.
template <class F>
decltype(auto) with_urdf(const std::string& path, const std::string& base_link, const std::string& tip_link, const UrdfOptions& options,
                         F&& f) {
  const int dof = urdf_chain_dof(path, base_link, tip_link);
  if (dof == 6) return f(load_urdf<6>(path, base_link, tip_link, options));
  if (dof != 7)
    throw Error("load_urdf('" + path + "'): the chain '" + base_link + "' -> '" + tip_link + "' has " + std::to_string(dof) +
                " movable joints; this library instantiates 6 and 7");
  return f(load_urdf<7>(path, base_link, tip_link, options));
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_URDF_TEMPLATES(EXTERN, N) \
  EXTERN template RobotModel<N> load_urdf<N>(const std::string&, const std::string&, const std::string&, const UrdfOptions&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_URDF_TEMPLATES)

}  // namespace fabrics

// The URDF parse itself (urdfdom, the folding of fixed links, the sphere generation) is compiled
// once: header-only, its definitions follow here; with fabrics::instantiations
// (FABRICS_EXTERN_TEMPLATES) they are in the library and this header does not include urdfdom.
#ifndef FABRICS_EXTERN_TEMPLATES
#include <fabrics/robot/urdf_impl.hpp>
#endif
