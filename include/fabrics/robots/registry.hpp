/// \file
/// The one table of bundled robots: name, DOF, factory, the frame goals are given for, and the
/// keypoint box of the thesis's success metric. Tools, the trainer and its config read it instead
/// of spelling robot names; a new bundled robot is one row here. Units: SI.
#pragma once

#include <fabrics/robots/robots.hpp>

#include <array>
#include <string>

namespace fabrics {

/// One bundled robot.
struct RobotEntry {
  const char* name;                         ///< registry name ("panda"), also RobotModel::name
  int dof;                                  ///< 6 or 7
  RobotModel<6> (*make6)();                 ///< factory when dof == 6 (else null)
  RobotModel<7> (*make7)();                 ///< factory when dof == 7 (else null)
  const char* goal_frame;                   ///< the frame problem sets and the trainer give goals for
  Eigen::Vector3d keypoint_center;          ///< keypoint box centre in goal_frame (m)
  Eigen::Vector3d keypoint_half_extents;    ///< keypoint box half side lengths (m)
};

/// Every bundled robot.
/// - panda: goals for `panda_hand`; keypoint box around the hand and fingers — the hand collision
///   mesh spans x ±0.032, y −0.104…0.100, z −0.026…0.066 m (franka_ros hand.stl), the fingers reach
///   z ≈ 0.112 m.
/// - ur5e: goals for its tip `tool0`; a 10 cm cube at the flange (no gripper in the model).
inline const std::array<RobotEntry, 2>& robot_registry() {
  static const std::array<RobotEntry, 2> table = {{
      {"panda", 7, nullptr, &robots::panda, "panda_hand", Eigen::Vector3d(0, 0, 0.043), Eigen::Vector3d(0.032, 0.104, 0.069)},
      {"ur5e", 6, &robots::ur5e, nullptr, "tool0", Eigen::Vector3d::Zero(), Eigen::Vector3d::Constant(0.05)},
  }};
  return table;
}

/// The registry's names joined by \p sep (for usage lines and error messages).
inline std::string robot_names(const char* sep = ", ") {
  std::string s;
  for (const RobotEntry& e : robot_registry()) s += (s.empty() ? "" : sep) + std::string(e.name);
  return s;
}

/// The entry called \p name, or nullptr.
inline const RobotEntry* find_robot(const std::string& name) {
  for (const RobotEntry& e : robot_registry())
    if (name == e.name) return &e;
  return nullptr;
}

/// The entry called \p name. \throws Error naming the unknown robot and the known ones.
inline const RobotEntry& robot_entry(const std::string& name) {
  if (const RobotEntry* e = find_robot(name)) return *e;
  throw Error("unknown robot '" + name + "' (bundled: " + robot_names() + ")");
}

/// Calls \p f with the bundled model called \p name (a RobotModel<6> or RobotModel<7>, chosen by the
/// entry's DOF) and returns what it returns (both instantiations must return the same type).
/// \throws Error on an unknown name.
template <class F>
decltype(auto) with_robot(const std::string& name, F&& f) {
  const RobotEntry& e = robot_entry(name);
  if (e.dof == 6) return f(e.make6());
  return f(e.make7());
}

}  // namespace fabrics
