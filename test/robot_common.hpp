// Helpers of the robot tests: random serial chains with random mass properties.
#pragma once

#include <fabrics/robot/dynamics.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/robots/robots.hpp>

#include "common.hpp"

namespace fabrics::test {

/// A random N-joint chain (revolute, with one prismatic joint when \p with_prismatic), random joint
/// origins and axes, random positive-definite inertias, and spheres on every link.
template <int N>
RobotModel<N> random_chain(Rng& rng, bool with_prismatic = true) {
  RobotModel<N> m;
  m.name = "random";
  m.base_link = "base";
  m.frames.push_back(Frame{"base", -1, Eigen::Isometry3d::Identity()});
  for (int i = 0; i < N; ++i) {
    m.joint_names[i] = "j" + std::to_string(i);
    m.link_names[i] = "l" + std::to_string(i);
    m.joint_types[i] = (with_prismatic && i == N / 2) ? JointType::kPrismatic : JointType::kRevolute;
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = random_mat<3, 1>(rng, -0.2, 0.2);
    X.linear() = Eigen::Quaterniond(random_mat<4, 1>(rng)).normalized().toRotationMatrix();
    m.joint_origins[i] = X;
    m.joint_axes[i] = random_mat<3, 1>(rng).normalized();
    Inertia in;
    in.mass = uniform(rng, 0.5, 3.0);
    in.com = random_mat<3, 1>(rng, -0.1, 0.1);
    const Eigen::Vector3d p = random_mat<3, 1>(rng, 0.01, 0.05);
    const Eigen::Matrix3d R = Eigen::Quaterniond(random_mat<4, 1>(rng)).normalized().toRotationMatrix();
    // principal moments obeying the triangle inequality
    const Eigen::Vector3d moments(p.y() + p.z(), p.x() + p.z(), p.x() + p.y());
    in.I_com = R * moments.asDiagonal() * R.transpose();
    m.link_inertias[i] = in;
    m.frames.push_back(Frame{m.link_names[i], i, Eigen::Isometry3d::Identity()});
    for (int s = 0; s < 3; ++s) m.spheres.push_back(CollisionSphere{i, random_mat<3, 1>(rng, -0.1, 0.1), 0.05});
  }
  Eigen::Isometry3d tip = Eigen::Isometry3d::Identity();
  tip.translation() = Eigen::Vector3d(0.0, 0.0, 0.1);
  m.frames.push_back(Frame{"tip", N - 1, tip});
  m.tip_frame = static_cast<int>(m.frames.size()) - 1;
  m.q_min.setConstant(-3.0);
  m.q_max.setConstant(3.0);
  m.qd_max.setConstant(2.0);
  m.qdd_max.setConstant(10.0);
  m.qddd_max.setConstant(5000.0);
  m.tau_max.setConstant(100.0);
  m.make_default_self_pairs();
  m.validate();
  return m;
}

/// The bundled Panda, built once per test binary.
inline const RobotModel<7>& bundled_panda() {
  static const RobotModel<7> m = robots::panda();
  return m;
}

}  // namespace fabrics::test
