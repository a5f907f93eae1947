/// \file
/// RobotModel<N>: the fixed description of a serial manipulator with compile-time DOF N —
/// joints, limits, link inertias, named frames, collision spheres, self-collision pairs, gravity.
/// Frames follow URDF: each moving link's frame is its joint's frame; the base frame is the root
/// link's frame. Units: SI (m, rad, s, kg, N, N·m).
#pragma once

#include <fabrics/core/types.hpp>

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace fabrics {

/// Kind of a joint of the chain.
enum class JointType {
  kRevolute,    ///< rotation about the axis, with position limits
  kContinuous,  ///< rotation about the axis without position limits (limits are ±∞)
  kPrismatic    ///< translation along the axis
};

/// Mass properties of one rigid body, in its own link frame.
struct Inertia {
  double mass = 0.0;                                        ///< kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();            ///< centre of mass in the link frame (m)
  Eigen::Matrix3d I_com = Eigen::Matrix3d::Zero();          ///< rotational inertia about the com, link axes (kg·m²)

  /// Rigid union of this body with \p other, whose pose in this body's frame is \p X_this_other
  /// (parallel-axis theorem).
  [[nodiscard]] Inertia merged(const Inertia& other, const Eigen::Isometry3d& X_this_other) const {
    Inertia out;
    out.mass = mass + other.mass;
    if (out.mass <= 0) return *this;
    const Eigen::Vector3d c2 = X_this_other * other.com;
    out.com = (mass * com + other.mass * c2) / out.mass;
    const Eigen::Matrix3d R = X_this_other.linear();
    auto shift = [](double m, const Eigen::Vector3d& d) {
      return Eigen::Matrix3d(m * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
    };
    out.I_com = I_com + shift(mass, com - out.com) + R * other.I_com * R.transpose() + shift(other.mass, c2 - out.com);
    return out;
  }
};

/// A collision sphere fixed on a link.
struct CollisionSphere {
  int link = -1;                                    ///< moving link index 0..N−1, or −1 for the base
  Eigen::Vector3d center = Eigen::Vector3d::Zero(); ///< centre in that link's frame (m)
  double radius = 0.0;                              ///< m
};

/// A named frame fixed on a link (every link, and the fixed children folded into them).
struct Frame {
  std::string name;                                        ///< e.g. "panda_hand_tcp"
  int link = -1;                                           ///< moving link index, or −1 for the base
  Eigen::Isometry3d X_link_frame = Eigen::Isometry3d::Identity();  ///< pose in the link frame
};

/// Fixed description of a serial chain with N actuated joints. Joint i moves link i; link i−1 (or
/// the base for i = 0) is its parent.
template <int N>
struct RobotModel {
  static_assert(N > 0, "RobotModel: N must be positive");
  /// Compile-time degrees of freedom.
  static constexpr int dof = N;

  std::string name;                               ///< robot name
  std::string base_link;                          ///< name of the base (root) link
  std::array<std::string, N> joint_names;         ///< joint i's name
  std::array<std::string, N> link_names;          ///< name of link i (child of joint i)
  std::array<JointType, N> joint_types{};         ///< joint kinds
  /// Pose of joint i's frame in its parent link frame at q = 0 (fixed joints before it folded in).
  std::array<Eigen::Isometry3d, N> joint_origins;
  std::array<Eigen::Vector3d, N> joint_axes;      ///< unit axis of joint i in its own frame

  Vec<N> q_min, q_max;       ///< position limits (rad or m; ±∞ for continuous joints)
  Vec<N> qd_max;             ///< velocity limits (rad/s or m/s), > 0
  Vec<N> qdd_max;            ///< acceleration limits (rad/s² or m/s²), > 0
  Vec<N> qddd_max;           ///< jerk limits (rad/s³ or m/s³), > 0
  Vec<N> tau_max;            ///< effort limits (N·m or N), > 0
  Vec<N> damping = Vec<N>::Zero();   ///< viscous joint damping (N·m·s/rad), for the simulator
  Vec<N> friction = Vec<N>::Zero();  ///< Coulomb joint friction (N·m), for the simulator
  Vec<N> q_neutral = Vec<N>::Zero(); ///< a comfortable, collision-free configuration ("ready")

  Inertia base_inertia;                  ///< mass properties of the base (not used by fixed-base dynamics)
  std::array<Inertia, N> link_inertias;  ///< link i's mass properties, fixed children folded in

  std::vector<Frame> frames;             ///< every named frame: base, links, folded fixed children
  int tip_frame = -1;                    ///< index in frames of the end-effector (tip) frame

  std::vector<CollisionSphere> spheres;        ///< collision spheres, sorted by link (base first)
  std::vector<std::pair<int, int>> self_pairs; ///< sphere index pairs checked for self-collision

  Eigen::Vector3d gravity{0.0, 0.0, -9.81};    ///< gravity in the base frame (m/s²)

  /// Index of the frame called \p frame_name. \throws Error naming the frame and the model if absent.
  [[nodiscard]] int frame_index(const std::string& frame_name) const {
    for (size_t i = 0; i < frames.size(); ++i)
      if (frames[i].name == frame_name) return static_cast<int>(i);
    throw Error("RobotModel '" + name + "': no frame named '" + frame_name + "'");
  }
  /// Index of the link called \p link_name (−1 for the base). \throws Error if absent.
  [[nodiscard]] int link_index(const std::string& link_name) const {
    if (link_name == base_link) return -1;
    for (int i = 0; i < N; ++i)
      if (link_names[i] == link_name) return i;
    throw Error("RobotModel '" + name + "': no link named '" + link_name + "'");
  }
  /// Index of the joint called \p joint_name. \throws Error if absent.
  [[nodiscard]] int joint_index(const std::string& joint_name) const {
    for (int i = 0; i < N; ++i)
      if (joint_names[i] == joint_name) return i;
    throw Error("RobotModel '" + name + "': no joint named '" + joint_name + "'");
  }

  /// Every sphere pair on links at least two apart in the chain (not adjacent, not the same link).
  /// Used when no explicit self-collision pair list is given.
  void make_default_self_pairs(int min_link_gap = 2) {
    self_pairs.clear();
    for (size_t a = 0; a < spheres.size(); ++a)
      for (size_t b = a + 1; b < spheres.size(); ++b)
        if (std::abs(spheres[a].link - spheres[b].link) >= min_link_gap)
          self_pairs.emplace_back(static_cast<int>(a), static_cast<int>(b));
  }

  /// The configuration at fraction u[j] ∈ [0, 1] of every joint's range: its limits, or [−π, π] for
  /// a joint without finite limits (continuous). Samplers draw u; nothing else spells the ranges.
  [[nodiscard]] Vec<N> configuration_at(const Vec<N>& u) const {
    Vec<N> q;
    for (int j = 0; j < N; ++j) {
      const double lo = std::isfinite(q_min[j]) ? q_min[j] : -M_PI;
      const double hi = std::isfinite(q_max[j]) ? q_max[j] : M_PI;
      q[j] = lo + (hi - lo) * u[j];
    }
    return q;
  }

  /// Checks the model's consistency. \throws Error naming the joint, link or field at fault.
  void validate() const {
    for (int i = 0; i < N; ++i) {
      const std::string j = "RobotModel '" + name + "' joint '" + joint_names[i] + "': ";
      if (!(std::abs(joint_axes[i].norm() - 1.0) < 1e-9)) throw Error(j + "axis is not a unit vector");
      if (!joint_origins[i].matrix().allFinite()) throw Error(j + "origin is not finite");
      if (joint_types[i] != JointType::kContinuous && !(q_min[i] <= q_max[i]))
        throw Error(j + "position limits are invalid (lower > upper or NaN)");
      if (!(qd_max[i] > 0) || !(qdd_max[i] > 0) || !(qddd_max[i] > 0) || !(tau_max[i] > 0))
        throw Error(j + "velocity, acceleration, jerk and effort limits must be positive");
      const Inertia& in = link_inertias[i];
      if (!(in.mass >= 0) || !in.com.allFinite() || !in.I_com.allFinite())
        throw Error("RobotModel '" + name + "' link '" + link_names[i] + "': invalid mass properties");
    }
    if (tip_frame < 0 || tip_frame >= static_cast<int>(frames.size()))
      throw Error("RobotModel '" + name + "': tip frame not set");
    for (size_t k = 0; k < spheres.size(); ++k) {
      const CollisionSphere& s = spheres[k];
      if (s.link < -1 || s.link >= N || !(s.radius > 0) || !s.center.allFinite())
        throw Error("RobotModel '" + name + "': collision sphere " + std::to_string(k) + " is invalid (link, radius or centre)");
      if (k > 0 && s.link < spheres[k - 1].link)
        throw Error("RobotModel '" + name + "': collision spheres must be sorted by link (sphere " + std::to_string(k) + ")");
    }
  }
};

}  // namespace fabrics
