// Helpers of the controller tests: random collision-free goals, the 1 cm / 15° test, hand-down poses.
#pragma once

#include "robot_common.hpp"

#include <fabrics/world/collision.hpp>

namespace fabrics::test {

/// A random collision-free configuration (self) with the hand above the floor.
inline Vec<7> random_free_configuration(Rng& rng, const CollisionChecker<7>& cc, KinematicsData<7>& kin) {
  const RobotModel<7>& m = bundled_panda();
  for (;;) {
    Vec<7> q;
    for (int i = 0; i < 7; ++i) q[i] = uniform(rng, m.q_min[i], m.q_max[i]);
    forward_kinematics(m, kin, q);
    sphere_kinematics(m, kin);
    bool low = false;
    for (int s = 0; s < kin.sphere_centers.rows(); ++s) low |= kin.sphere_centers(s, 2) < m.spheres[s].radius && m.spheres[s].link >= 1;
    if (!low && !cc.check_self(kin).any()) return q;
  }
}

inline bool at_goal(const Eigen::Isometry3d& X, const Eigen::Isometry3d& G) {
  return (X.translation() - G.translation()).norm() <= 0.01 &&
         Eigen::AngleAxisd(X.linear().transpose() * G.linear()).angle() <= 15.0 * M_PI / 180.0;
}

/// The pose at \p p with the hand pointing down (z along −z of the base).
inline Eigen::Isometry3d down(const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X.translation() = p;
  return X;
}


}  // namespace fabrics::test
