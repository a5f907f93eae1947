/// \file
/// The definitions of problem_set.hpp's compiled functions (the JSON reader and writer, nlohmann/json).
/// Included by problem_set.hpp in header-only use, and once by fabrics::instantiations
/// (fabrics/compiled.hpp), where FABRICS_COMPILED makes them ordinary external functions.
#pragma once

#include <fabrics/sim/problem_set.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

namespace fabrics {

namespace internal {

inline std::vector<double> json_numbers(const nlohmann::json& j, const std::string& field, std::size_t n, const std::string& at) {
  if (!j.is_array() || (n && j.size() != n))
    throw Error(at + ": field '" + field + "' must be an array of " + (n ? std::to_string(n) + " " : "") + "numbers");
  std::vector<double> v;
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) throw Error(at + ": field '" + field + "'[" + std::to_string(i) + "] is not a number");
    const double x = j[i].get<double>();
    if (!std::isfinite(x)) throw Error(at + ": field '" + field + "'[" + std::to_string(i) + "] is not finite");
    v.push_back(x);
  }
  return v;
}
inline const nlohmann::json& json_field(const nlohmann::json& obj, const std::string& key, const std::string& at) {
  if (!obj.is_object()) throw Error(at + ": expected an object");
  auto it = obj.find(key);
  if (it == obj.end()) throw Error(at + ": missing field '" + key + "'");
  return *it;
}
inline double json_positive(const nlohmann::json& obj, const std::string& key, const std::string& at) {
  const nlohmann::json& j = json_field(obj, key, at);
  if (!j.is_number() || !(j.get<double>() > 0) || !std::isfinite(j.get<double>()))
    throw Error(at + ": field '" + key + "' must be a positive number");
  return j.get<double>();
}
inline Eigen::Isometry3d json_pose(const nlohmann::json& obj, const std::string& at, bool rotation_optional) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const std::vector<double> p = json_numbers(json_field(obj, "position", at), "position", 3, at);
  X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  if (obj.contains("quaternion_wxyz") || !rotation_optional) {
    const std::vector<double> q = json_numbers(json_field(obj, "quaternion_wxyz", at), "quaternion_wxyz", 4, at);
    Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
    const double n = quat.norm();
    if (std::abs(n - 1.0) > 1e-3)
      throw Error(at + ": field 'quaternion_wxyz' has norm " + std::to_string(n) + ", expected a unit quaternion");
    X.linear() = quat.normalized().toRotationMatrix();
  }
  return X;
}
inline nlohmann::json json_vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
inline nlohmann::json json_quat(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  if (q.w() < 0) q.coeffs() *= -1.0;
  return {q.w(), q.x(), q.y(), q.z()};
}

inline Obstacle parse_obstacle(const nlohmann::json& j, const std::string& at) {
  const nlohmann::json& type = json_field(j, "type", at);
  if (!type.is_string()) throw Error(at + ": field 'type' must be a string");
  const std::string t = type.get<std::string>();
  Obstacle o;
  if (t == "box") {
    const std::vector<double> s = json_numbers(json_field(j, "size", at), "size", 3, at);
    if (s[0] <= 0 || s[1] <= 0 || s[2] <= 0) throw Error(at + ": field 'size' must be positive");
    o = Obstacle::box(Eigen::Vector3d(s[0], s[1], s[2]), json_pose(j, at, true));
  } else if (t == "sphere") {
    o = Obstacle::sphere(json_positive(j, "radius", at), json_pose(j, at, true).translation());
  } else if (t == "cylinder") {
    o = Obstacle::cylinder(json_positive(j, "radius", at), json_positive(j, "length", at), json_pose(j, at, true));
  } else if (t == "capsule") {
    o = Obstacle::capsule(json_positive(j, "radius", at), json_positive(j, "length", at), json_pose(j, at, true));
  } else {
    throw Error(at + ": unknown obstacle type '" + t + "' (box, sphere, cylinder, capsule)");
  }
  if (j.contains("velocity")) {
    const auto v = json_numbers(j["velocity"], "velocity", 3, at);
    o.v_WO = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (j.contains("angular_velocity")) {
    const auto w = json_numbers(j["angular_velocity"], "angular_velocity", 3, at);
    o.w_WO = Eigen::Vector3d(w[0], w[1], w[2]);
  }
  return o;
}
}  // namespace internal

namespace internal {
inline ProblemSet parse_problem_set_json(const nlohmann::json& root, const std::string& what);
}  // namespace internal


/// Parses problem-set JSON \p text; \p what (a file name) prefixes every error.
FABRICS_COMPILED ProblemSet parse_problem_set(const std::string& text, const std::string& what) {
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // syntax, and numbers out of range
    throw Error(what + ": malformed JSON: " + e.what());
  }
  try {
    return internal::parse_problem_set_json(root, what);
  } catch (const nlohmann::json::exception& e) {  // a value of the wrong type the checks let through
    throw Error(what + ": " + e.what());
  }
}

namespace internal {
inline ProblemSet parse_problem_set_json(const nlohmann::json& root, const std::string& what) {
  ProblemSet set;
  const nlohmann::json& robot = internal::json_field(root, "robot", what);
  if (!robot.is_string() || robot.get<std::string>().empty()) throw Error(what + ": field 'robot' must be a non-empty string");
  set.robot = robot.get<std::string>();
  const nlohmann::json& problems = internal::json_field(root, "problems", what);
  if (!problems.is_array()) throw Error(what + ": field 'problems' must be an array");
  std::set<std::string> names;
  for (std::size_t i = 0; i < problems.size(); ++i) {
    const nlohmann::json& pj = problems[i];
    std::string at = what + ": problem " + std::to_string(i);
    Problem p;
    const nlohmann::json& name = internal::json_field(pj, "name", at);
    if (!name.is_string() || name.get<std::string>().empty()) throw Error(at + ": field 'name' must be a non-empty string");
    p.name = name.get<std::string>();
    at += " ('" + p.name + "')";
    if (!names.insert(p.name).second) throw Error(at + ": duplicate problem name");
    if (pj.contains("obstacles")) {
      const nlohmann::json& obs = pj["obstacles"];
      if (!obs.is_array()) throw Error(at + ": field 'obstacles' must be an array");
      for (std::size_t k = 0; k < obs.size(); ++k) {
        const std::string oat = at + ": obstacles[" + std::to_string(k) + "]";
        p.world.add(internal::parse_obstacle(obs[k], oat));
        if (!obs[k].contains("allowed_contact")) continue;
        const nlohmann::json& ac = obs[k]["allowed_contact"];
        AllowedContact a;
        a.obstacle = static_cast<int>(k);
        if (ac.is_boolean()) {
          if (!ac.get<bool>()) continue;
          a.all_links = true;
        } else if (ac.is_array()) {
          for (const nlohmann::json& l : ac) {
            if (!l.is_string() || l.get<std::string>().empty())
              throw Error(oat + ": field 'allowed_contact' must be true or a list of link names");
            a.links.push_back(l.get<std::string>());
          }
        } else {
          throw Error(oat + ": field 'allowed_contact' must be true or a list of link names");
        }
        p.allowed_contacts.push_back(std::move(a));
      }
    }
    p.start = internal::json_numbers(internal::json_field(pj, "start", at), "start", 0, at);
    if (p.start.empty()) throw Error(at + ": field 'start' is empty");
    const nlohmann::json& goal = internal::json_field(pj, "goal", at);
    const std::string gat = at + ": goal";
    const nlohmann::json& frame = internal::json_field(goal, "frame", gat);
    if (!frame.is_string() || frame.get<std::string>().empty()) throw Error(gat + ": field 'frame' must be a non-empty string");
    p.goal.frame = frame.get<std::string>();
    p.goal.X_BG = internal::json_pose(goal, gat, false);
    if (goal.contains("configuration")) p.goal.configuration = internal::json_numbers(goal["configuration"], "configuration", 0, gat);
    set.problems.push_back(std::move(p));
  }
  return set;
}

}  // namespace internal


/// Loads and validates the problem set at \p path (throws fabrics::Error naming the file, problem, field).
FABRICS_COMPILED ProblemSet load_problem_set(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_problem_set(ss.str(), path);
}


/// The JSON text of \p set (round-trips through parse_problem_set).
FABRICS_COMPILED std::string to_json(const ProblemSet& set) {
  nlohmann::json root;
  root["robot"] = set.robot;
  root["problems"] = nlohmann::json::array();
  for (const Problem& p : set.problems) {
    nlohmann::json pj;
    pj["name"] = p.name;
    pj["obstacles"] = nlohmann::json::array();
    for (int k = 0; k < p.world.size(); ++k) {
      const Obstacle& o = p.world.obstacles()[static_cast<std::size_t>(k)];
      nlohmann::json oj;
      switch (o.type) {
        case ShapeType::kBox: oj["type"] = "box", oj["size"] = internal::json_vec(o.size); break;
        case ShapeType::kSphere: oj["type"] = "sphere", oj["radius"] = o.radius; break;
        case ShapeType::kCylinder: oj["type"] = "cylinder", oj["radius"] = o.radius, oj["length"] = o.length; break;
        default: oj["type"] = "capsule", oj["radius"] = o.radius, oj["length"] = o.length; break;
      }
      oj["position"] = internal::json_vec(o.X_WO.translation());
      if (o.type != ShapeType::kSphere) oj["quaternion_wxyz"] = internal::json_quat(o.X_WO.linear());
      if (!o.v_WO.isZero()) oj["velocity"] = internal::json_vec(o.v_WO);
      if (!o.w_WO.isZero()) oj["angular_velocity"] = internal::json_vec(o.w_WO);
      for (const AllowedContact& a : p.allowed_contacts) {
        if (a.obstacle != k) continue;
        if (a.all_links) {
          oj["allowed_contact"] = true;
          break;
        }
        if (!oj.contains("allowed_contact")) oj["allowed_contact"] = nlohmann::json::array();
        for (const std::string& l : a.links) oj["allowed_contact"].push_back(l);
      }
      pj["obstacles"].push_back(oj);
    }
    pj["start"] = p.start;
    pj["goal"] = {{"frame", p.goal.frame}, {"position", internal::json_vec(p.goal.X_BG.translation())},
                  {"quaternion_wxyz", internal::json_quat(p.goal.X_BG.linear())}};
    if (!p.goal.configuration.empty()) pj["goal"]["configuration"] = p.goal.configuration;
    root["problems"].push_back(pj);
  }
  return root.dump(1);
}


/// Writes \p set to \p path atomically (temporary file beside it, then rename): a failed write
/// leaves the previous file as it was.
FABRICS_COMPILED void save_problem_set(const ProblemSet& set, const std::string& path) { write_file_atomic(path, to_json(set)); }

}  // namespace fabrics
