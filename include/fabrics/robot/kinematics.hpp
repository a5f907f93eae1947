/// \file
/// Forward kinematics of a RobotModel<N>: one pass gives every link pose, joint axis, link
/// velocity and velocity-product acceleration; from it, frame poses, 6×N geometric Jacobians
/// ([linear; angular], base frame), and positions, Jacobians and J̇q̇ of points fixed on links —
/// all collision spheres at once. Model / data split: KinematicsData holds every buffer,
/// preallocated for the model; nothing allocates after construction. Units: SI, base frame.
#pragma once

#include <fabrics/core/random.hpp>
#include <fabrics/robot/model.hpp>

#include <algorithm>
#include <array>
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

  /// Sphere centres in the base frame, one row per sphere (S×3).
  Eigen::Matrix<double, Eigen::Dynamic, 3> sphere_centers;
  /// Sphere-centre Jacobians by rows of x, y, z: sphere_J[a](s, j) = ∂c_s,a/∂q_j (three S×N).
  std::array<Eigen::Matrix<double, Eigen::Dynamic, N>, 3> sphere_J;
  /// J̇q̇ of every sphere centre, one row per sphere (S×3).
  Eigen::Matrix<double, Eigen::Dynamic, 3> sphere_jdot_qdot;
  /// Sphere centres in their link frames (S×3, copied from the model).
  Eigen::Matrix<double, Eigen::Dynamic, 3> sphere_local;
  /// Scratch buffer (one value per sphere), so no pass allocates.
  Eigen::VectorXd sphere_scratch;
  /// Spheres of link k (−1 = base) are rows [link_begin[k + 1], link_begin[k + 2]).
  std::array<int, N + 2> link_begin{};

  KinematicsData() { X_BL.fill(Eigen::Isometry3d::Identity()); }
  /// Preallocates for \p model's spheres (which RobotModel::validate requires sorted by link).
  explicit KinematicsData(const RobotModel<N>& model) : KinematicsData() { resize(model); }
  /// Preallocates for \p model's spheres.
  void resize(const RobotModel<N>& model) {
    const auto S = static_cast<Eigen::Index>(model.spheres.size());
    sphere_centers.setZero(S, 3);
    sphere_jdot_qdot.setZero(S, 3);
    sphere_local.resize(S, 3);
    sphere_scratch.setZero(S);
    for (auto& J : sphere_J) J.setZero(S, N);
    link_begin.fill(0);
    for (Eigen::Index s = 0; s < S; ++s) {
      sphere_local.row(s) = model.spheres[s].center.transpose();
      for (int k = model.spheres[s].link + 2; k < N + 2; ++k) ++link_begin[k];
    }
  }
  /// The 3×N Jacobian of sphere \p s's centre (a copy).
  [[nodiscard]] Mat<3, N> sphere_jacobian(int s) const {
    Mat<3, N> J;
    for (int a = 0; a < 3; ++a) J.row(a) = sphere_J[a].row(s);
    return J;
  }
};

/// Each link's bounding sphere, from its collision spheres: index k + 1 for link k (index 0 the
/// base, link −1). The centre is the centroid of the link's sphere centres (link frame), the radius
/// reaches the farthest sphere's surface (−1: a link without spheres). The repulsion components'
/// screens (TickKinematics) and CollisionChecker's broad phase use it.
template <int N>
struct LinkBounds {
  std::array<Eigen::Vector3d, N + 1> center;  ///< in the link's frame (m)
  std::array<double, N + 1> radius{};         ///< (m); −1 where the link has no spheres

  explicit LinkBounds(const RobotModel<N>& model) {
    for (int k = -1; k < N; ++k) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      int n = 0;
      for (const CollisionSphere& s : model.spheres)
        if (s.link == k) {
          c += s.center;
          ++n;
        }
      if (n > 0) c /= n;
      double r = 0;
      for (const CollisionSphere& s : model.spheres)
        if (s.link == k) r = std::max(r, (s.center - c).norm() + s.radius);
      center[static_cast<size_t>(k + 1)] = c;
      radius[static_cast<size_t>(k + 1)] = n > 0 ? r : -1.0;
    }
  }
  /// The centres in the base frame at the link poses of \p kin (after forward_kinematics), into \p out.
  void world_centers(const KinematicsData<N>& kin, std::array<Eigen::Vector3d, N + 1>& out) const {
    out[0] = center[0];
    for (int k = 0; k < N; ++k) out[static_cast<size_t>(k + 1)] = kin.X_BL[static_cast<size_t>(k)] * center[static_cast<size_t>(k + 1)];
  }
};

namespace internal {
/// R ← R · Rot(axis, qi) in place (fast path for the common axis +z of URDF joints).
inline void rotate_about_axis(Eigen::Matrix3d& R, const Eigen::Vector3d& axis, double qi) {
  const double c = std::cos(qi), s = std::sin(qi);
  if (axis.x() == 0.0 && axis.y() == 0.0 && axis.z() == 1.0) {
    const Eigen::Vector3d c0 = R.col(0), c1 = R.col(1);
    R.col(0) = c * c0 + s * c1;
    R.col(1) = c * c1 - s * c0;
    return;
  }
  Eigen::Matrix3d K;
  K << 0, -axis.z(), axis.y(), axis.z(), 0, -axis.x(), -axis.y(), axis.x(), 0;
  const Eigen::Matrix3d Rot = Eigen::Matrix3d::Identity() + s * K + (1.0 - c) * (K * K);
  R = (R * Rot).eval();
}
}  // namespace internal

/// Link poses and joint axes at q (no velocities). Fills data.X_BL, data.z, data.o.
template <int N>
void forward_kinematics(const RobotModel<N>& model, KinematicsData<N>& data, const VecIn<N>& q) {
  data.q = q;
  for (int i = 0; i < N; ++i) {
    const Eigen::Isometry3d& X_PJ = model.joint_origins[i];
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    if (i == 0) {
      R = X_PJ.linear();
      p = X_PJ.translation();
    } else {
      const Eigen::Matrix3d& Rp = data.X_BL[i - 1].linear();
      R.noalias() = Rp * X_PJ.linear();
      p.noalias() = Rp * X_PJ.translation();
      p += data.X_BL[i - 1].translation();
    }
    data.z[i].noalias() = R * model.joint_axes[i];
    if (model.joint_types[i] == JointType::kPrismatic) {
      p += data.z[i] * q[i];
    } else {
      internal::rotate_about_axis(R, model.joint_axes[i], q[i]);
    }
    data.X_BL[i].linear() = R;
    data.X_BL[i].translation() = p;
    data.o[i] = p;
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
    if (model.joint_types[i] == JointType::kPrismatic) {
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
    if (model.joint_types[j] == JointType::kPrismatic) {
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

/// Centres and Jacobians of every collision sphere, after forward_kinematics. Works link by link
/// on contiguous rows (spheres are sorted by link), so the inner loops vectorise.
template <int N>
void sphere_kinematics(const RobotModel<N>& model, KinematicsData<N>& data) {
  const int S = static_cast<int>(data.sphere_local.rows());
  const int nb = data.link_begin[1];
  data.sphere_centers.topRows(nb) = data.sphere_local.topRows(nb);
  for (int k = 0; k < N; ++k) {
    const int b = data.link_begin[k + 1], n = data.link_begin[k + 2] - b;
    if (n == 0) continue;
    const Eigen::Matrix3d& R = data.X_BL[k].linear();
    const auto lx = data.sphere_local.col(0).segment(b, n).array();
    const auto ly = data.sphere_local.col(1).segment(b, n).array();
    const auto lz = data.sphere_local.col(2).segment(b, n).array();
    for (int a = 0; a < 3; ++a)  // explicit, not a small dynamic-size GEMM (call overhead dominates)
      data.sphere_centers.col(a).segment(b, n).array() = R(a, 0) * lx + R(a, 1) * ly + R(a, 2) * lz + data.o[k][a];
  }
  for (int j = 0; j < N; ++j) {
    const int b = data.link_begin[j + 1], n = S - b;
    if (n == 0) continue;
    const Eigen::Vector3d& z = data.z[j];
    if (model.joint_types[j] == JointType::kPrismatic) {
      for (int a = 0; a < 3; ++a) data.sphere_J[a].col(j).segment(b, n).setConstant(z[a]);
      continue;
    }
    const Eigen::Vector3d m = data.o[j].cross(z);  // z × (p − o) = z × p + o × z
    const auto px = data.sphere_centers.col(0).segment(b, n).array();
    const auto py = data.sphere_centers.col(1).segment(b, n).array();
    const auto pz = data.sphere_centers.col(2).segment(b, n).array();
    data.sphere_J[0].col(j).segment(b, n).array() = z.y() * pz - z.z() * py + m.x();
    data.sphere_J[1].col(j).segment(b, n).array() = z.z() * px - z.x() * pz + m.y();
    data.sphere_J[2].col(j).segment(b, n).array() = z.x() * py - z.y() * px + m.z();
  }
}

/// J̇q̇ of every collision sphere centre, after the velocity pass and sphere_kinematics:
/// a = dv + dw × r + w (w·r) − ‖w‖² r, r = c − o, link by link.
template <int N>
void sphere_jdot_qdot(const RobotModel<N>& model, KinematicsData<N>& data) {
  (void)model;
  data.sphere_jdot_qdot.topRows(data.link_begin[1]).setZero();
  for (int k = 0; k < N; ++k) {
    const int b = data.link_begin[k + 1], n = data.link_begin[k + 2] - b;
    if (n == 0) continue;
    const Eigen::Vector3d &w = data.w[k], &dw = data.dw[k], &dv = data.dv[k], &o = data.o[k];
    const double w2 = w.squaredNorm();
    const auto rx = data.sphere_centers.col(0).segment(b, n).array() - o.x();
    const auto ry = data.sphere_centers.col(1).segment(b, n).array() - o.y();
    const auto rz = data.sphere_centers.col(2).segment(b, n).array() - o.z();
    auto wr = data.sphere_scratch.segment(b, n).array();
    wr = w.x() * rx + w.y() * ry + w.z() * rz;
    data.sphere_jdot_qdot.col(0).segment(b, n).array() = dv.x() + dw.y() * rz - dw.z() * ry + w.x() * wr - w2 * rx;
    data.sphere_jdot_qdot.col(1).segment(b, n).array() = dv.y() + dw.z() * rx - dw.x() * rz + w.y() * wr - w2 * ry;
    data.sphere_jdot_qdot.col(2).segment(b, n).array() = dv.z() + dw.x() * ry - dw.y() * rx + w.z() * wr - w2 * rz;
  }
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

/// Removes from model.self_pairs every sphere pair whose clearance at configuration \p q is below
/// \p min_clearance (m). Pairs that nearly touch in a comfortable pose (e.g. the Panda's wrist
/// housings, 1.5 cm apart in its ready pose) are close by design, like the pairs MoveIt disables
/// because they collide in the default pose; a barrier on them would only fight the attractors.
template <int N>
void prune_self_pairs(RobotModel<N>& model, const VecIn<N>& q, double min_clearance) {
  KinematicsData<N> kin(model);
  forward_kinematics(model, kin, q);
  sphere_kinematics(model, kin);
  std::vector<std::pair<int, int>> kept;
  kept.reserve(model.self_pairs.size());
  for (const auto& [a, b] : model.self_pairs) {
    const double x = (kin.sphere_centers.row(a) - kin.sphere_centers.row(b)).norm() - model.spheres[a].radius -
                     model.spheres[b].radius;
    if (x >= min_clearance) kept.emplace_back(a, b);
  }
  model.self_pairs = std::move(kept);
}

/// Removes from model.self_pairs every pair that never comes within \p reach (m) of touching in
/// \p samples configurations drawn uniformly within the joint limits (continuous joints: ±π) by a
/// generator seeded with \p seed — the pairs MoveIt's setup assistant calls "never in collision".
/// Deterministic for a given seed; a barrier on such pairs would only cost time.
template <int N>
void prune_unreachable_self_pairs(RobotModel<N>& model, int samples, double reach, unsigned long long seed) {
  std::vector<char> keep(model.self_pairs.size(), 0);
  KinematicsData<N> kin(model);
  SplitMix64 rng(seed ? seed : 1);  // portable, so the generated headers are identical everywhere
  for (int k = 0; k < samples; ++k) {
    Vec<N> u;
    for (int i = 0; i < N; ++i) u[i] = rng.uniform();
    const Vec<N> q = model.configuration_at(u);
    forward_kinematics(model, kin, q);
    sphere_kinematics(model, kin);
    for (size_t p = 0; p < model.self_pairs.size(); ++p) {
      if (keep[p]) continue;
      const auto [a, b] = model.self_pairs[p];
      const double rr = model.spheres[a].radius + model.spheres[b].radius + reach;
      if ((kin.sphere_centers.row(a) - kin.sphere_centers.row(b)).squaredNorm() < rr * rr) keep[p] = 1;
    }
  }
  std::vector<std::pair<int, int>> kept;
  for (size_t p = 0; p < model.self_pairs.size(); ++p)
    if (keep[p]) kept.push_back(model.self_pairs[p]);
  model.self_pairs = std::move(kept);
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_KINEMATICS_TEMPLATES(EXTERN, N) \
  EXTERN template void forward_kinematics<N>(const RobotModel<N>&, KinematicsData<N>&, const Vec<N>&); \
  EXTERN template void forward_kinematics<N>(const RobotModel<N>&, KinematicsData<N>&, const Vec<N>&, const Vec<N>&); \
  EXTERN template void sphere_kinematics<N>(const RobotModel<N>&, KinematicsData<N>&); \
  EXTERN template void sphere_jdot_qdot<N>(const RobotModel<N>&, KinematicsData<N>&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_KINEMATICS_TEMPLATES)

}  // namespace fabrics
