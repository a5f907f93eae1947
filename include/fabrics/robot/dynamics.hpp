/// \file
/// Rigid-body dynamics of a fixed-base serial RobotModel<N> (Featherstone): inverse dynamics
/// (RNEA), joint-space inertia (CRBA), forward dynamics (ABA), gravity and Coriolis terms for
/// computed-torque tracking (thesis eq. 3.11–3.12): M(q)q̈ + C(q, q̇)q̇ + g(q) = τ.
/// Spatial vectors are written in the base frame at its origin, [angular; linear]; joint friction
/// and damping are left to the simulator. DynamicsData holds every buffer; nothing allocates.
/// Units: SI.
#pragma once

#include <fabrics/robot/kinematics.hpp>

namespace fabrics {

/// Spatial inertia in the base frame about its origin: mass m, first moment h = m c and
/// rotational inertia Ī about the origin. As a 6×6 matrix: [[Ī, [h]×], [[h]×ᵀ, m 1]].
struct SpatialInertia {
  double m = 0.0;                                   ///< kg
  Eigen::Vector3d h = Eigen::Vector3d::Zero();      ///< kg·m
  Eigen::Matrix3d Ibar = Eigen::Matrix3d::Zero();   ///< kg·m²

  /// I·v for a spatial motion v = [ω; v₀] → force [n₀; f].
  [[nodiscard]] Vec<6> operator*(const Vec<6>& v) const {
    const Eigen::Vector3d w = v.head<3>(), v0 = v.tail<3>();
    Vec<6> f;
    f.head<3>() = Ibar * w + h.cross(v0);
    f.tail<3>() = m * v0 + w.cross(h);
    return f;
  }
  /// Adds another inertia (bodies rigidly joined).
  SpatialInertia& operator+=(const SpatialInertia& o) {
    m += o.m;
    h += o.h;
    Ibar += o.Ibar;
    return *this;
  }
  /// The 6×6 matrix.
  [[nodiscard]] Mat<6, 6> matrix() const {
    Mat<6, 6> I;
    Eigen::Matrix3d hx;
    hx << 0, -h.z(), h.y(), h.z(), 0, -h.x(), -h.y(), h.x(), 0;
    I << Ibar, hx, hx.transpose(), m * Eigen::Matrix3d::Identity();
    return I;
  }
};

/// Buffers and results of the dynamics algorithms.
template <int N>
struct DynamicsData {
  KinematicsData<N> kin;                  ///< kinematics pass shared by the algorithms
  std::array<SpatialInertia, N> I;        ///< link spatial inertias at the current q
  std::array<Vec<6>, N> S;                ///< joint motion subspaces
  std::array<Vec<6>, N> vel, acc, f, c, pA, U;
  std::array<Mat<6, 6>, N> IA;            ///< articulated inertias (ABA)
  std::array<Eigen::Matrix3d, N> R_local; ///< rotation of link i in its parent (RNEA)
  std::array<Eigen::Vector3d, N> p_local; ///< origin of link i in its parent (RNEA)
  std::array<Eigen::Vector3d, N> F, Nm;   ///< link force and moment at the com, local axes (RNEA)
  Vec<N> D, u;
  Vec<N> tau = Vec<N>::Zero();            ///< result of rnea / gravity / coriolis
  Vec<N> qdd = Vec<N>::Zero();            ///< result of aba
  Mat<N, N> M = Mat<N, N>::Zero();        ///< result of crba

  DynamicsData() = default;
  /// Preallocates for \p model.
  explicit DynamicsData(const RobotModel<N>& model) : kin(model) {}
};

namespace internal {
/// Spatial motion cross product v ×ₘ m.
inline Vec<6> cross_motion(const Vec<6>& v, const Vec<6>& m) {
  Vec<6> r;
  r.head<3>() = v.head<3>().cross(m.head<3>());
  r.tail<3>() = v.head<3>().cross(m.tail<3>()) + v.tail<3>().cross(m.head<3>());
  return r;
}
/// Spatial force cross product v ×* f.
inline Vec<6> cross_force(const Vec<6>& v, const Vec<6>& f) {
  Vec<6> r;
  r.head<3>() = v.head<3>().cross(f.head<3>()) + v.tail<3>().cross(f.tail<3>());
  r.tail<3>() = v.head<3>().cross(f.tail<3>());
  return r;
}
/// Link poses, motion subspaces and spatial inertias at q.
template <int N>
void dynamics_geometry(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q) {
  forward_kinematics(model, d.kin, q);
  for (int i = 0; i < N; ++i) {
    const Eigen::Vector3d& z = d.kin.z[i];
    if (model.joint_types[i] == JointType::kPrismatic) {
      d.S[i] << 0, 0, 0, z;
    } else {
      d.S[i] << z, d.kin.o[i].cross(z);
    }
    const Inertia& in = model.link_inertias[i];
    const Eigen::Matrix3d R = d.kin.X_BL[i].linear();
    const Eigen::Vector3d c = d.kin.X_BL[i] * in.com;
    d.I[i].m = in.mass;
    d.I[i].h = in.mass * c;
    d.I[i].Ibar = R * in.I_com * R.transpose() + in.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
  }
}
}  // namespace internal

/// Inverse dynamics τ = M(q)q̈ + C(q, q̇)q̇ + g(q) by the recursive Newton–Euler algorithm, in
/// link-local coordinates (3-D vectors; link inertias used as stored, no rotation of tensors).
/// Returns a reference to data.tau.
template <int N>
const Vec<N>& rnea(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q, const VecIn<N>& qd, const VecIn<N>& qdd) {
  Eigen::Vector3d w = Eigen::Vector3d::Zero(), dw = Eigen::Vector3d::Zero(), a = -model.gravity;
  for (int i = 0; i < N; ++i) {
    // pose of link i in its parent: R_i, p_i
    Eigen::Matrix3d& R = d.R_local[i];
    Eigen::Vector3d& p = d.p_local[i];
    R = model.joint_origins[i].linear();
    p = model.joint_origins[i].translation();
    const Eigen::Vector3d& z = model.joint_axes[i];
    const bool prismatic = model.joint_types[i] == JointType::kPrismatic;
    if (prismatic) {
      p.noalias() += R * (z * q[i]);
    } else {
      internal::rotate_about_axis(R, z, q[i]);
    }
    const Eigen::Vector3d a_parent = a + dw.cross(p) + w.cross(w.cross(p));
    const Eigen::Vector3d wp = R.transpose() * w, dwp = R.transpose() * dw;
    a.noalias() = R.transpose() * a_parent;
    if (prismatic) {
      w = wp;
      dw = dwp;
      a += 2.0 * w.cross(z * qd[i]) + z * qdd[i];
    } else {
      w = wp + z * qd[i];
      dw = dwp + wp.cross(z * qd[i]) + z * qdd[i];
    }
    const Inertia& in = model.link_inertias[i];
    const Eigen::Vector3d ac = a + dw.cross(in.com) + w.cross(w.cross(in.com));
    d.F[i] = in.mass * ac;
    d.Nm[i] = in.I_com * dw + w.cross(in.I_com * w);
  }
  Eigen::Vector3d f = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
  for (int i = N - 1; i >= 0; --i) {
    const Inertia& in = model.link_inertias[i];
    // f, n hold the child's force and moment expressed in this link (R_{i+1} f_{i+1})
    const Eigen::Vector3d fi = d.F[i] + f;
    const Eigen::Vector3d ni = d.Nm[i] + n + in.com.cross(d.F[i]) + (i + 1 < N ? d.p_local[i + 1].cross(f) : Eigen::Vector3d::Zero());
    d.tau[i] = model.joint_types[i] == JointType::kPrismatic ? model.joint_axes[i].dot(fi) : model.joint_axes[i].dot(ni);
    f.noalias() = d.R_local[i] * fi;
    n.noalias() = d.R_local[i] * ni;
  }
  return d.tau;
}

/// Joint-space inertia matrix M(q) by the composite-rigid-body algorithm (symmetric positive
/// definite). Returns a reference to data.M.
template <int N>
const Mat<N, N>& crba(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q) {
  internal::dynamics_geometry(model, d, q);
  SpatialInertia Ic;
  for (int i = N - 1; i >= 0; --i) {
    Ic += d.I[i];
    const Vec<6> F = Ic * d.S[i];
    for (int j = 0; j <= i; ++j) d.M(i, j) = d.M(j, i) = d.S[j].dot(F);
  }
  return d.M;
}

/// Forward dynamics q̈ = M⁻¹(τ − C q̇ − g) by the articulated-body algorithm. Returns data.qdd.
template <int N>
const Vec<N>& aba(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q, const VecIn<N>& qd, const VecIn<N>& tau) {
  internal::dynamics_geometry(model, d, q);
  Vec<6> v = Vec<6>::Zero();
  for (int i = 0; i < N; ++i) {
    const Vec<6> sq = d.S[i] * qd[i];
    v += sq;
    d.vel[i] = v;
    d.c[i] = internal::cross_motion(v, sq);
    d.IA[i] = d.I[i].matrix();
    d.pA[i] = internal::cross_force(v, d.I[i] * v);
  }
  for (int i = N - 1; i >= 0; --i) {
    d.U[i].noalias() = d.IA[i] * d.S[i];
    d.D[i] = d.S[i].dot(d.U[i]);
    d.u[i] = tau[i] - d.S[i].dot(d.pA[i]);
    if (i > 0) {
      const Mat<6, 6> Ia = d.IA[i] - d.U[i] * (d.U[i].transpose() / d.D[i]);
      d.pA[i - 1] += d.pA[i] + Ia * d.c[i] + d.U[i] * (d.u[i] / d.D[i]);
      d.IA[i - 1] += Ia;
    }
  }
  Vec<6> a;
  a << 0, 0, 0, -model.gravity;
  for (int i = 0; i < N; ++i) {
    a += d.c[i];
    d.qdd[i] = (d.u[i] - d.U[i].dot(a)) / d.D[i];
    a += d.S[i] * d.qdd[i];
  }
  return d.qdd;
}

/// Gravity torques g(q) = rnea(q, 0, 0). Returns data.tau.
template <int N>
const Vec<N>& gravity_torques(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q) {
  return rnea(model, d, q, Vec<N>::Zero(), Vec<N>::Zero());
}

/// Coriolis and centrifugal torques C(q, q̇)q̇ = rnea(q, q̇, 0) − g(q). Returns data.tau.
template <int N>
const Vec<N>& coriolis_torques(const RobotModel<N>& model, DynamicsData<N>& d, const VecIn<N>& q, const VecIn<N>& qd) {
  const Vec<N> g = gravity_torques(model, d, q);
  rnea(model, d, q, qd, Vec<N>::Zero());
  d.tau -= g;
  return d.tau;
}

/// Convenience: τ = rnea(q, q̇, q̈) by value (allocates its buffers; use the data overload in loops).
template <int N>
[[nodiscard]] Vec<N> rnea(const RobotModel<N>& model, const VecIn<N>& q, const VecIn<N>& qd, const VecIn<N>& qdd) {
  DynamicsData<N> d(model);
  return rnea(model, d, q, qd, qdd);
}
/// Convenience: M(q) by value.
template <int N>
[[nodiscard]] Mat<N, N> crba(const RobotModel<N>& model, const VecIn<N>& q) {
  DynamicsData<N> d(model);
  return crba(model, d, q);
}
/// Convenience: q̈ = aba(q, q̇, τ) by value.
template <int N>
[[nodiscard]] Vec<N> aba(const RobotModel<N>& model, const VecIn<N>& q, const VecIn<N>& qd, const VecIn<N>& tau) {
  DynamicsData<N> d(model);
  return aba(model, d, q, qd, tau);
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_DYNAMICS_TEMPLATES(EXTERN, N) \
  EXTERN template const Vec<N>& rnea<N>(const RobotModel<N>&, DynamicsData<N>&, const Vec<N>&, const Vec<N>&, const Vec<N>&); \
  EXTERN template const Mat<N, N>& crba<N>(const RobotModel<N>&, DynamicsData<N>&, const Vec<N>&); \
  EXTERN template const Vec<N>& aba<N>(const RobotModel<N>&, DynamicsData<N>&, const Vec<N>&, const Vec<N>&, const Vec<N>&); \
  EXTERN template const Vec<N>& gravity_torques<N>(const RobotModel<N>&, DynamicsData<N>&, const Vec<N>&); \
  EXTERN template const Vec<N>& coriolis_torques<N>(const RobotModel<N>&, DynamicsData<N>&, const Vec<N>&, const Vec<N>&);

FABRICS_EXTERN_COMMON_DOFS(FABRICS_DYNAMICS_TEMPLATES)

}  // namespace fabrics
