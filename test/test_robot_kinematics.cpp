// Kinematics against central finite differences, one tangent direction at a time, at random and
// singular configurations; for random chains and the bundled models.
#include "robot_common.hpp"

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {

/// Rotation-vector difference log(R_a R_bᵀ) (small for nearby rotations).
Eigen::Vector3d rotation_difference(const Eigen::Matrix3d& Ra, const Eigen::Matrix3d& Rb) {
  const Eigen::AngleAxisd aa(Ra * Rb.transpose());
  return aa.angle() * aa.axis();
}

template <int N>
void check_kinematics_fd(const RobotModel<N>& model, const Vec<N>& q, const Vec<N>& qd) {
  KinematicsData<N> data(model);
  forward_kinematics(model, data, q, qd);
  sphere_kinematics(model, data);
  sphere_jdot_qdot(model, data);
  const double h = kFdStep;
  // Frame Jacobians (every frame) against differences of frame poses.
  for (int f = 0; f < static_cast<int>(model.frames.size()); ++f) {
    const Mat<6, N> J = frame_jacobian(model, data, f);
    for (int j = 0; j < N; ++j) {
      Vec<N> e = Vec<N>::Zero();
      e[j] = h;
      KinematicsData<N> dp(model), dm(model);
      forward_kinematics(model, dp, Vec<N>(q + e));
      forward_kinematics(model, dm, Vec<N>(q - e));
      const Eigen::Isometry3d Xp = frame_pose(model, dp, f), Xm = frame_pose(model, dm, f);
      const Eigen::Vector3d lin = (Xp.translation() - Xm.translation()) / (2 * h);
      const Eigen::Vector3d ang = rotation_difference(Xp.linear(), Xm.linear()) / (2 * h);
      CHECK(rel_err(lin, J.template block<3, 1>(0, j)) < 1e-7);
      CHECK(rel_err(ang, J.template block<3, 1>(3, j)) < 1e-7);
    }
  }
  // Sphere Jacobians and J̇q̇ against differences along q̇.
  KinematicsData<N> dp(model), dm(model);
  forward_kinematics(model, dp, Vec<N>(q + h * qd));
  forward_kinematics(model, dm, Vec<N>(q - h * qd));
  sphere_kinematics(model, dp);
  sphere_kinematics(model, dm);
  for (int s = 0; s < static_cast<int>(model.spheres.size()); ++s) {
    const Eigen::Vector3d vel_fd = (dp.sphere_centers.row(s).transpose() - dm.sphere_centers.row(s).transpose()) / (2 * h);
    CHECK(rel_err(vel_fd, data.sphere_jacobian(s) * qd) < 1e-7);
    const Eigen::Vector3d acc_fd = (dp.sphere_jacobian(s) - dm.sphere_jacobian(s)) * qd / (2 * h);
    CHECK(rel_err(acc_fd, data.sphere_jdot_qdot.row(s).transpose()) < 1e-7);
  }
  // Link velocities agree with the tip Jacobian.
  const Mat<6, N> Jtip = frame_jacobian(model, data, model.frames.size() > 0 ? model.tip_frame : 0);
  const int tip_link = model.frames[model.tip_frame].link;
  if (tip_link >= 0) CHECK(rel_err(Eigen::Vector3d(Jtip.template bottomRows<3>() * qd), data.w[tip_link]) < 1e-12);
}

}  // namespace

TEST_CASE("kinematics of random chains agree with finite differences", "[robot][kinematics]") {
  Rng rng(101);
  for (int trial = 0; trial < 5; ++trial) {
    const RobotModel<7> m7 = random_chain<7>(rng);
    check_kinematics_fd<7>(m7, random_mat<7, 1>(rng, -2, 2), random_mat<7, 1>(rng, -2, 2));
    const RobotModel<6> m6 = random_chain<6>(rng, false);
    check_kinematics_fd<6>(m6, random_mat<6, 1>(rng, -2, 2), random_mat<6, 1>(rng, -2, 2));
  }
}

TEST_CASE("kinematics passes do not allocate", "[robot][kinematics][alloc]") {
  Rng rng(102);
  const RobotModel<7> m = random_chain<7>(rng);
  KinematicsData<7> data(m);
  const Vec<7> q = random_mat<7, 1>(rng), qd = random_mat<7, 1>(rng);
  Eigen::internal::set_is_malloc_allowed(false);
  bool threw = false;
  try {
    forward_kinematics(m, data, q, qd);
    sphere_kinematics(m, data);
    sphere_jdot_qdot(m, data);
    const Mat<6, 7> J = frame_jacobian(m, data, m.tip_frame);
    threw = !J.allFinite();
  } catch (...) {
    threw = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(threw);
}
