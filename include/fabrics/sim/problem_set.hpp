/// \file
/// Problem sets: the JSON exchange format of tools/ and the evaluation (DESIGN.md). Robot base
/// frame, metres, radians, quaternions written [w, x, y, z]:
/// \code{.json}
/// { "robot": "panda",
///   "problems": [ { "name": "shelf-0001",
///       "obstacles": [ {"type": "box", "size": [0.4, 0.6, 0.02], "position": [0.5, 0, 0.4], "quaternion_wxyz": [1, 0, 0, 0]},
///                      {"type": "cylinder", "radius": 0.05, "length": 0.3, "position": [..], "quaternion_wxyz": [..]},
///                      {"type": "sphere", "radius": 0.1, "position": [..]} ],
///       "start": [0, -0.78, 0, -2.36, 0, 1.57, 0.78],
///       "goal": {"frame": "panda_hand", "position": [..], "quaternion_wxyz": [..]} } ] }
/// \endcode
/// Extensions: obstacle type "capsule" (radius, length along z); optional "velocity" and
/// "angular_velocity" (world frame, m/s and rad/s) for moving obstacles; optional "allowed_contact"
/// (a list of link names that may touch the obstacle, or true for every link: AllowedContact); optional goal
/// "configuration" (joint values the goal was made from). Loading validates every field and refuses
/// a malformed file with its path, the problem (index and name) and the field; nothing half-loaded
/// is returned. Saving is atomic (temporary file + rename). With problem_set_impl.hpp, the only library headers that include nlohmann/json.
#pragma once

#include <string>
#include <vector>

#include <fabrics/core/types.hpp>
#include <fabrics/io.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/world.hpp>

namespace fabrics {

/// The goal of a problem: a pose of a named robot frame in the base frame.
struct ProblemGoal {
  std::string frame;                                     ///< Frame the pose is for (e.g. "panda_hand").
  Eigen::Isometry3d X_BG = Eigen::Isometry3d::Identity();  ///< Goal pose in the base frame.
  std::vector<double> configuration;                     ///< Joint values that reach it (optional, may be empty).
};

/// An allowed-collision entry of a problem: robot links that may touch one obstacle (the
/// gripper and its grasp target, a tool and its fixture). JSON: the obstacle's optional
/// "allowed_contact", a list of link (or frame) names, or `true` for every link.
struct AllowedContact {
  int obstacle = 0;                ///< Index of the obstacle in the problem's world.
  bool all_links = false;          ///< Every link of the robot may touch it.
  std::vector<std::string> links;  ///< Names of the links (any frame of a link names it) that may touch it.
};

/// One motion problem: obstacles, start configuration, goal.
struct Problem {
  std::string name;               ///< Unique name within its set.
  World world;                    ///< Obstacles (static or moving).
  std::vector<double> start;      ///< Start configuration (rad or m), one value per joint.
  ProblemGoal goal;               ///< Goal pose.
  /// Contacts that are not collisions (none by default). Resolved against a robot by
  /// apply_allowed_contacts, which sets Obstacle::allowed_contact.
  std::vector<AllowedContact> allowed_contacts;
};

/// Sets Obstacle::allowed_contact in \p world (the problem's world or a copy of it) from
/// \p problem's allowed-contact entries, resolving link names against \p model.
/// \throws Error naming the problem, the obstacle and the unknown link.
template <int N>
void apply_allowed_contacts(const RobotModel<N>& model, const Problem& problem, World& world) {
  for (const AllowedContact& a : problem.allowed_contacts) {
    const std::string at = "problem '" + problem.name + "': obstacles[" + std::to_string(a.obstacle) + "].allowed_contact";
    if (a.obstacle < 0 || a.obstacle >= world.size()) throw Error(at + ": no such obstacle");
    Obstacle& o = world.obstacle(a.obstacle);
    if (a.all_links) o.allowed_contact = Obstacle::kAllLinks;
    for (const std::string& link : a.links) {
      int f;
      try {
        f = model.frame_index(link);
      } catch (const Error& e) {
        throw Error(at + ": " + e.what());
      }
      o.allow_contact(model.frames[static_cast<std::size_t>(f)].link);
    }
  }
}

/// A named robot and its problems.
struct ProblemSet {
  std::string robot;              ///< Robot name ("panda", "ur5e", ...).
  std::vector<Problem> problems;  ///< The problems, in file order.

  /// Checks every problem against \p model: start length and limits, goal frame, goal
  /// configuration length. Throws fabrics::Error naming the problem and the field.
  template <int N>
  void validate(const RobotModel<N>& model) const {
    for (std::size_t i = 0; i < problems.size(); ++i) {
      const Problem& p = problems[i];
      const std::string at = "problem " + std::to_string(i) + " ('" + p.name + "')";
      if (static_cast<int>(p.start.size()) != N)
        throw Error(at + ": 'start' has " + std::to_string(p.start.size()) + " values, the robot has " + std::to_string(N) + " joints");
      for (int j = 0; j < N; ++j)
        if (p.start[j] < model.q_min[j] - 1e-9 || p.start[j] > model.q_max[j] + 1e-9)
          throw Error(at + ": 'start'[" + std::to_string(j) + "] = " + std::to_string(p.start[j]) + " outside the limits of joint '" +
                      model.joint_names[j] + "'");
      try {
        (void)model.frame_index(p.goal.frame);
      } catch (const Error& e) {
        throw Error(at + ": 'goal.frame': " + e.what());
      }
      if (!p.goal.configuration.empty() && static_cast<int>(p.goal.configuration.size()) != N)
        throw Error(at + ": 'goal.configuration' has " + std::to_string(p.goal.configuration.size()) + " values, expected " + std::to_string(N));
      if (!p.allowed_contacts.empty()) {  // every allowed-contact link name resolves
        World w = p.world;
        apply_allowed_contacts(model, p, w);
      }
    }
  }
};

/// Parses problem-set JSON \p text; \p what (a file name) prefixes every error.
FABRICS_COMPILED ProblemSet parse_problem_set(const std::string& text, const std::string& what);

/// Loads and validates the problem set at \p path (throws fabrics::Error naming the file, problem, field).
FABRICS_COMPILED ProblemSet load_problem_set(const std::string& path);

/// The JSON text of \p set (round-trips through parse_problem_set).
FABRICS_COMPILED std::string to_json(const ProblemSet& set);

/// Writes \p set to \p path atomically (temporary file beside it, then rename): a failed write
/// leaves the previous file as it was.
FABRICS_COMPILED void save_problem_set(const ProblemSet& set, const std::string& path);

}  // namespace fabrics

// The JSON reader and writer (nlohmann/json) are compiled once: header-only, their definitions
// follow here; with fabrics::instantiations (FABRICS_EXTERN_TEMPLATES) they are in the library.
#ifndef FABRICS_EXTERN_TEMPLATES
#include <fabrics/sim/problem_set_impl.hpp>
#endif
