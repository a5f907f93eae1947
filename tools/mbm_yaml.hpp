// MotionBenchMaker / MoveIt YAML readers of fabrics-mbm-import (and its fuzz target): scenes
// (world.collision_objects) and requests (start_state, goal_constraints). Every malformed input
// gives a fabrics::Error naming the file and the field; yaml-cpp's own exceptions are translated.
#pragma once

#include <fabrics/fabrics.hpp>

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace mbm {

/// Refuses text nested deeper than \p max_depth brackets or braces (yaml-cpp recurses per level and
/// would overflow the stack on adversarial input).
inline void check_depth(const std::string& text, const std::string& what, int max_depth = 64) {
  int depth = 0;
  for (char c : text) {
    if (c == '[' || c == '{') {
      if (++depth > max_depth) throw fabrics::Error(what + ": nested deeper than " + std::to_string(max_depth) + " levels");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

/// Parses YAML \p text (named \p what in errors).
inline YAML::Node parse_yaml(const std::string& text, const std::string& what) {
  check_depth(text, what);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw fabrics::Error(what + ": not YAML: " + e.what());
  }
}

/// Reads and parses the YAML file \p path.
inline YAML::Node load_yaml(const std::string& path) {
  return parse_yaml(fabrics::read_file(path, "YAML file"), path);
}

/// A number at \p n, or an Error naming \p at.
inline double number(const YAML::Node& n, const std::string& at) {
  try {
    if (!n || !n.IsScalar()) throw fabrics::Error(at + ": expected a number");
    const double x = n.as<double>();
    if (!std::isfinite(x)) throw fabrics::Error(at + ": not finite");
    return x;
  } catch (const YAML::Exception&) {
    throw fabrics::Error(at + ": expected a number");
  }
}

/// A string at \p n (\p fallback if absent), or an Error naming \p at.
inline std::string text(const YAML::Node& n, const std::string& at, const std::string& fallback = "") {
  if (!n) return fallback;
  if (!n.IsScalar()) throw fabrics::Error(at + ": expected a string");
  return n.Scalar();
}

/// A MoveIt pose {position: [x, y, z], orientation: [x, y, z, w]}.
inline Eigen::Isometry3d pose_of(const YAML::Node& p, const std::string& at) {
  if (!p.IsMap()) throw fabrics::Error(at + ": expected a map with 'position' and 'orientation'");
  const YAML::Node pos = p["position"], ori = p["orientation"];
  if (!pos || !pos.IsSequence() || pos.size() != 3) throw fabrics::Error(at + ": 'position' must be 3 numbers");
  if (!ori || !ori.IsSequence() || ori.size() != 4) throw fabrics::Error(at + ": 'orientation' must be 4 numbers [x, y, z, w]");
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(number(pos[0], at + ": position"), number(pos[1], at + ": position"), number(pos[2], at + ": position"));
  Eigen::Quaterniond q(number(ori[3], at + ": orientation"), number(ori[0], at + ": orientation"), number(ori[1], at + ": orientation"),
                       number(ori[2], at + ": orientation"));
  if (!(q.norm() > 0.5)) throw fabrics::Error(at + ": degenerate quaternion");
  X.linear() = q.normalized().toRotationMatrix();
  return X;
}

/// The obstacles of a MoveIt planning scene \p root (world.collision_objects[] with primitives and
/// primitive_poses; an object-level pose is composed with them). \p what names it in errors.
inline fabrics::World scene_from_yaml(const YAML::Node& root, const std::string& what) {
  fabrics::World w;
  if (!root.IsMap() || !root["world"] || !root["world"].IsMap()) return w;
  const YAML::Node objects = root["world"]["collision_objects"];
  if (!objects) return w;
  if (!objects.IsSequence()) throw fabrics::Error(what + ": world.collision_objects must be a list");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const YAML::Node o = objects[i];
    std::string at = what + ": collision_objects[" + std::to_string(i) + "]";
    if (!o.IsMap()) throw fabrics::Error(at + ": expected a map");
    at += " ('" + text(o["id"], at + ": id") + "')";
    const Eigen::Isometry3d X_obj = o["pose"] ? pose_of(o["pose"], at + ": pose") : Eigen::Isometry3d::Identity();
    const YAML::Node prims = o["primitives"], poses = o["primitive_poses"];
    if (!prims) continue;
    if (!prims.IsSequence() || !poses || !poses.IsSequence() || poses.size() != prims.size())
      throw fabrics::Error(at + ": primitives and primitive_poses must be lists of the same length");
    for (std::size_t k = 0; k < prims.size(); ++k) {
      const std::string pat = at + ": primitives[" + std::to_string(k) + "]";
      if (!prims[k].IsMap()) throw fabrics::Error(pat + ": expected a map");
      const std::string type = text(prims[k]["type"], pat + ": type");
      const YAML::Node d = prims[k]["dimensions"];
      const Eigen::Isometry3d X = X_obj * pose_of(poses[k], pat);
      const std::size_t want = type == "box" ? 3 : type == "cylinder" ? 2 : type == "sphere" ? 1 : 0;
      if (want == 0) throw fabrics::Error(pat + ": unsupported primitive type '" + type + "'");
      if (!d || !d.IsSequence() || d.size() != want)
        throw fabrics::Error(pat + ": " + type + " dimensions must be " +
                             (type == "box" ? "[x, y, z]" : type == "cylinder" ? "[height, radius]" : "[radius]"));
      const std::string dat = pat + ": dimensions";
      try {
        if (type == "box") w.add(fabrics::Obstacle::box(Eigen::Vector3d(number(d[0], dat), number(d[1], dat), number(d[2], dat)), X));
        else if (type == "cylinder") w.add(fabrics::Obstacle::cylinder(number(d[1], dat), number(d[0], dat), X));
        else w.add(fabrics::Obstacle::sphere(number(d[0], dat), X.translation()));
      } catch (const fabrics::Error& e) {
        throw fabrics::Error(pat + ": " + e.what());
      }
    }
  }
  return w;
}

/// The obstacles of the scene file \p path.
inline fabrics::World read_scene(const std::string& path) { return scene_from_yaml(load_yaml(path), path); }

/// Start and goal joint positions by joint name of a MoveIt motion plan request (start_state.joint_state,
/// goal_constraints[0].joint_constraints).
struct Request {
  std::map<std::string, double> start, goal;  ///< Joint name → position (rad or m).
};

/// Reads a request \p req (named \p what in errors).
inline Request request_from_yaml(const YAML::Node& req, const std::string& what) {
  Request r;
  if (!req.IsMap()) throw fabrics::Error(what + ": expected a map with start_state and goal_constraints");
  const YAML::Node js = req["start_state"] && req["start_state"].IsMap() ? req["start_state"]["joint_state"] : YAML::Node();
  if (!js || !js.IsMap() || !js["name"] || !js["name"].IsSequence() || !js["position"] || !js["position"].IsSequence() ||
      js["name"].size() != js["position"].size())
    throw fabrics::Error(what + ": start_state.joint_state needs lists 'name' and 'position' of the same length");
  for (std::size_t i = 0; i < js["name"].size(); ++i)
    r.start[text(js["name"][i], what + ": start_state.joint_state.name")] = number(js["position"][i], what + ": start_state.joint_state.position");
  const YAML::Node gc = req["goal_constraints"];
  if (!gc || !gc.IsSequence() || gc.size() == 0 || !gc[0].IsMap() || !gc[0]["joint_constraints"] || !gc[0]["joint_constraints"].IsSequence())
    throw fabrics::Error(what + ": goal_constraints[0].joint_constraints must be a list");
  for (const YAML::Node& c : gc[0]["joint_constraints"]) {
    if (!c.IsMap()) throw fabrics::Error(what + ": goal_constraints[0].joint_constraints: expected maps");
    r.goal[text(c["joint_name"], what + ": joint_name")] = number(c["position"], what + ": joint_constraints.position");
  }
  return r;
}

/// Reads the request file \p path.
inline Request read_request(const std::string& path) { return request_from_yaml(load_yaml(path), path); }

}  // namespace mbm
