/// \file
/// Forward kinematics of a RobotModel<N>: one pass gives every link pose, joint axis, link
/// velocity and velocity-product acceleration; from it, frame poses, 6×N geometric Jacobians
/// ([linear; angular], base frame), and positions, Jacobians and J̇q̇ of points fixed on links —
/// all collision spheres at once. Model / data split: KinematicsData holds every buffer,
/// preallocated for the model; nothing allocates after construction. Units: SI, base frame.
#pragma once

#include <fabrics/robot/model.hpp>

#include <cmath>

namespace fabrics {

/// Buffers and results of one forward-kinematics pass for a given model.
template <int N>
struct KinematicsData {
  Vec<N> q = Vec<N>::Zero();            ///< configuration of the last pass
  Vec<N> qd = Vec<N>::Zero();           ///< velocity of the last pass
  std::array<Eigen::Isometry3d, N> X_BL;  ///< pose of link i in the base frame
  std::array<Eigen::Vector3d, N> z;       ///< joint i's axis in the base frame
  std::array<Eigen::Vector3d, N> o;       ///< origin of link i in the base frame (on joint i's axis)
  std::array<Eigen::Vector3d, N> w;       ///< angular velocity of link i (rad/s)
  std::array<Eigen::Vector3d, N> v;       ///< linear velocity of link i's origin (m/s)
  std::array<Eigen::Vector3d, N> dw;      ///< angular acceleration of link i at q̈ = 0
  std::array<Eigen::Vector3d, N> dv;      ///< linear acceleration of link i's origin at q̈ = 0

  Eigen::Matrix3Xd sphere_centers;              ///< 3×S sphere centres in the base frame
  std::vector<Mat<3, N>> sphere_jacobians;      ///< ∂c/∂q per sphere
  Eigen::Matrix3Xd sphere_jdot_qdot;            ///< 3×S J̇q̇ per sphere

  KinematicsData() = default;
  /// Preallocates for \p model's spheres.
  explicit KinematicsData(const RobotModel<N>& model) { resize(model); }
  /// Preallocates for \p model's spheres.
  void resize(const RobotModel<N>& model) {
    const auto S = static_cast<Eigen::Index>(model.spheres.size());
    sphere_centers.setZero(3, S);
    sphere_jdot_qdot.setZero(3, S);
    sphere_jacobians.assign(model.spheres.size(), Mat<3, N>::Zero());
  }
};

namespace internal {
/// Local transform of joint i at position qi: translation or rotation about the unit axis.
inline Eigen::Isometry3d joint_motion(JointType type, const Eigen::Vector3d& axis, double qi) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (type == JointType::Prismatic) {
    X.translation() = axis * qi;
  } else {
    X.linear() = Eigen::AngleAxisd(qi, axis).toRotationMatrix();
  }
  return X;
}
}  // namespace internal

/// Link poses and joint axes at q (no velocities). Fills data.X_BL, data.z, data.o.
template <int N>
void forward_kinematics(const RobotModel<N>& model, KinematicsData<N>& data, const VecIn<N>& q) {
  data.q = q;
  for (int i = 0; i < N; ++i) {
    const Eigen::Isometry3d X_BJ = i == 0 ? model.joint_origins[0] : data.X_BL[i - 1] * model.joint_origins[i];
    data.z[i] = X_BJ.linear() * model.joint_axes[i];
    data.X_BL[i] = X_BJ * internal::joint_motion(model.joint_types[i], model.joint_axes[i], q[i]);
    data.o[i] = data.X_BL[i].translation();
  }
}

/// Link poses, velocities and velocity-product accelerations (q̈ = 0) at (q, q̇).
template <int N>
void forward_kinematics(const RobotModel<N>& model, KinematicsData<N>& data, const VecIn<N>& q, const VecIn<N>& qd) {
  forward_kinematics(model, data, q);
  data.qd = qd;
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw = Eigen::Vector3d::Zero(), dv = Eigen::Vector3d::Zero();
  Eigen::Vector3d o_prev = Eigen::Vector3d::Zero();
  for (int i = 0; i < N; ++i) {
    const Eigen::Vector3d d = data.o[i] - o_prev;
    const Eigen::Vector3d zq = data.z[i] * qd[i];
    dv += dw.cross(d) + w.cross(w.cross(d));
    v += w.cross(d);
    if (model.joint_types[i] == JointType::Prismatic) {
      v += zq;
      dv += 2.0 * w.cross(zq);
    } else {
      dw += w.cross(zq);
      w += zq;
    }
    data.w[i] = w;
    data.v[i] = v;
    data.dw[i] = dw;
    data.dv[i] = dv;
    o_prev = data.o[i];
  }
}

/// Pose of frame \p frame (index into model.frames) in the base frame, after forward_kinematics.
template <int N>
[[nodiscard]] Eigen::Isometry3d frame_pose(const RobotModel<N>& model, const KinematicsData<N>& data, int frame) {
  const Frame& f = model.frames[frame];
  return f.link < 0 ? f.X_link_frame : data.X_BL[f.link] * f.X_link_frame;
}

/// 6×N geometric Jacobian [linear; angular] in the base frame of a point p_B (base coordinates)
/// fixed on link \p link, after forward_kinematics.
template <int N>
void point_jacobian(const RobotModel<N>& model, const KinematicsData<N>& data, int link, const Eigen::Vector3d& p_B,
                    Mat<6, N>& J) {
  J.setZero();
  for (int j = 0; j <= link; ++j) {
    if (model.joint_types[j] == JointType::Prismatic) {
      J.template block<3, 1>(0, j) = data.z[j];
    } else {
      J.template block<3, 1>(0, j) = data.z[j].cross(p_B - data.o[j]);
      J.template block<3, 1>(3, j) = data.z[j];
    }
  }
}

/// 6×N geometric Jacobian of frame \p frame, after forward_kinematics.
template <int N>
[[nodiscard]] Mat<6, N> frame_jacobian(const RobotModel<N>& model, const KinematicsData<N>& data, int frame) {
  Mat<6, N> J;
  point_jacobian(model, data, model.frames[frame].link, frame_pose(model, data, frame).translation(), J);
  return J;
}

/// J̇q̇ (linear part) of a point p_B fixed on link \p link, after the velocity pass:
/// a = dv + dw × r + w × (w × r), r = p − o.
template <int N>
[[nodiscard]] Eigen::Vector3d point_jdot_qdot(const KinematicsData<N>& data, int link, const Eigen::Vector3d& p_B) {
  if (link < 0) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d r = p_B - data.o[link];
  return data.dv[link] + data.dw[link].cross(r) + data.w[link].cross(data.w[link].cross(r));
}

/// Centres and 3×N Jacobians of every collision sphere, after forward_kinematics.
template <int N>
void sphere_kinematics(const RobotModel<N>& model, KinematicsData<N>& data) {
  const int S = static_cast<int>(model.spheres.size());
  for (int s = 0; s < S; ++s) {
    const CollisionSphere& sp = model.spheres[s];
    Mat<3, N>& J = data.sphere_jacobians[s];
    if (sp.link < 0) {
      data.sphere_centers.col(s) = sp.center;
      J.setZero();
      continue;
    }
    const Eigen::Vector3d p = data.X_BL[sp.link] * sp.center;
    data.sphere_centers.col(s) = p;
    for (int j = 0; j <= sp.link; ++j)
      J.col(j) = model.joint_types[j] == JointType::Prismatic ? data.z[j] : data.z[j].cross(p - data.o[j]);
    for (int j = sp.link + 1; j < N; ++j) J.col(j).setZero();
  }
}

/// J̇q̇ of every collision sphere centre, after the velocity pass and sphere_kinematics.
template <int N>
void sphere_jdot_qdot(const RobotModel<N>& model, KinematicsData<N>& data) {
  const int S = static_cast<int>(model.spheres.size());
  for (int s = 0; s < S; ++s)
    data.sphere_jdot_qdot.col(s) = point_jdot_qdot(data, model.spheres[s].link, data.sphere_centers.col(s));
}

/// Pose of the model's tip frame (for robots::panda(): panda_hand) in the base frame.
template <int N>
[[nodiscard]] Eigen::Isometry3d ee_pose(const RobotModel<N>& model, const VecIn<N>& q) {
  KinematicsData<N> data;
  forward_kinematics(model, data, q);
  return frame_pose(model, data, model.tip_frame);
}

/// 6×N geometric Jacobian [linear; angular] of the tip frame in the base frame.
template <int N>
[[nodiscard]] Mat<6, N> ee_jacobian(const RobotModel<N>& model, const VecIn<N>& q) {
  KinematicsData<N> data;
  forward_kinematics(model, data, q);
  return frame_jacobian(model, data, model.tip_frame);
}

/// Pose of the frame called \p frame_name. \throws Error if the model has no such frame.
template <int N>
[[nodiscard]] Eigen::Isometry3d frame_pose(const RobotModel<N>& model, const VecIn<N>& q, const std::string& frame_name) {
  const int f = model.frame_index(frame_name);
  KinematicsData<N> data;
  forward_kinematics(model, data, q);
  return frame_pose(model, data, f);
}

}  // namespace fabrics
