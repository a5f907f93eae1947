// The reach example's scene, shared by examples/reach.cpp and the Python bindings' agreement test
// (test/python/reference.cpp), so both roll out the same problem.
#pragma once

#include <fabrics/world/world.hpp>

#include <Eigen/Geometry>

#include <cmath>

namespace fabrics::examples {

/// A 4 cm thick, 30 cm wide, 30 cm tall box standing on the floor between the Panda's ready pose
/// and a goal on its far side (base frame, m): the hand has to go over it and come down behind it.
struct ReachScene {
  World world;                                                 ///< the box
  Eigen::Isometry3d X_goal = Eigen::Isometry3d::Identity();   ///< goal pose of panda_hand, pointing down
  const char* goal_frame = "panda_hand";                       ///< the frame the goal is for

  ReachScene() {
    Eigen::Isometry3d X_box = Eigen::Isometry3d::Identity();
    X_box.translation() = Eigen::Vector3d(0.45, 0.0, 0.15);
    world.add(Obstacle::box(Eigen::Vector3d(0.04, 0.3, 0.3), X_box));
    X_goal.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
    X_goal.translation() = Eigen::Vector3d(0.62, 0.0, 0.35);
  }
};

}  // namespace fabrics::examples
