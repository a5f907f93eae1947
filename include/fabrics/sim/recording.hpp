/// \file
/// Rollouts recorded for replay: link and obstacle poses at a fixed interval, written as the JSON the
/// rollout viewer reads (`fabrics-eval --record DIR`, `fabrics-view`).
#pragma once

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/world/world.hpp>

namespace fabrics {

/// One rollout's motion: per frame the pose of every moving link and of every obstacle, and the
/// position of the goal frame (the end-effector path). Poses are x, y, z (m), qx, qy, qz, qw.
struct Recording {
  double dt = 0;                ///< Robot time between frames (s).
  int frames = 0;               ///< Frames recorded.
  int links = 0;                ///< Link poses per frame.
  int obstacles = 0;            ///< Obstacle poses per frame.
  std::vector<double> time;     ///< Robot time of every frame (s).
  std::vector<float> link_poses;      ///< frames × links × 7.
  std::vector<float> obstacle_poses;  ///< frames × obstacles × 7.
  std::vector<float> ee;              ///< frames × 3: the goal frame's position (m).
  std::vector<double> step_times;     ///< Wall time of every control step (s): fabric step, or policy step.

  /// Appends the state at robot time \p t: links from \p kin (placed by forward_kinematics), the
  /// obstacles of \p world, the goal frame's position \p ee_position.
  template <int N>
  void add(double t, const KinematicsData<N>& kin, const World& world, const Eigen::Vector3d& ee_position) {
    if (frames == 0) links = N, obstacles = world.size();
    if (world.size() != obstacles) throw Error("Recording: the world's obstacle count changed during the rollout");
    time.push_back(t);
    for (int i = 0; i < N; ++i) push_pose(link_poses, kin.X_BL[i]);
    for (const Obstacle& o : world.obstacles()) push_pose(obstacle_poses, o.X_WO);
    for (int k = 0; k < 3; ++k) ee.push_back(static_cast<float>(ee_position(k)));
    ++frames;
  }

 private:
  static void push_pose(std::vector<float>& out, const Eigen::Isometry3d& X) {
    const Eigen::Quaterniond q(X.linear());
    const double v[7] = {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
    for (double x : v) out.push_back(static_cast<float>(x));
  }
};

namespace internal {
inline std::string json_number(double x, int digits = 5) {
  if (!std::isfinite(x)) return "null";
  char b[48];
  std::snprintf(b, sizeof b, "%.*g", digits, x);
  return b;
}
template <class V>
std::string json_array(const V& v, int digits = 5) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + json_number(v[i], digits);
  return s + "]";
}
inline std::string json_string(const std::string& x) {
  std::string s = "\"";
  for (char c : x) {
    if (c == '"' || c == '\\') s += '\\', s += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      s += b;
    } else s += c;
  }
  return s + "\"";
}
}  // namespace internal

/// The robot's collision geometry as the viewer reads it: {"name", "dof", "spheres": [{"link", "c", "r"}]}
/// (link −1: the base; centres in the link frame, m).
template <int N>
std::string robot_geometry_json(const RobotModel<N>& model) {
  std::string s = "{\"name\":" + internal::json_string(model.name) + ",\"dof\":" + std::to_string(N) + ",\"spheres\":[";
  for (std::size_t k = 0; k < model.spheres.size(); ++k) {
    const CollisionSphere& c = model.spheres[k];
    s += (k ? "," : "") + std::string("{\"link\":") + std::to_string(c.link) + ",\"c\":" +
         internal::json_array(std::vector<double>{c.center.x(), c.center.y(), c.center.z()}) + ",\"r\":" + internal::json_number(c.radius) + "}";
  }
  return s + "]}";
}

/// One recorded rollout as the viewer reads it: problem name, \p metrics (a JSON object, shown beside
/// the replay), the goal pose, the obstacles' shapes and the frames of \p rec.
inline std::string recording_json(const Problem& problem, const World& world, const std::string& metrics, const Recording& rec) {
  const Eigen::Isometry3d& G = problem.goal.X_BG;
  const Eigen::Quaterniond qg(G.linear());
  std::string s = "{\"name\":" + internal::json_string(problem.name) + ",\"metrics\":" + metrics + ",\"goal\":" +
                  internal::json_array(std::vector<double>{G.translation().x(), G.translation().y(), G.translation().z(), qg.x(), qg.y(),
                                                          qg.z(), qg.w()}) +
                  ",\"obstacles\":[";
  for (int i = 0; i < world.size(); ++i) {
    const Obstacle& o = world.obstacles()[static_cast<std::size_t>(i)];
    const char* type = o.type == ShapeType::kBox ? "box" : o.type == ShapeType::kSphere ? "sphere" : o.type == ShapeType::kCylinder ? "cylinder" : "capsule";
    s += (i ? "," : "") + std::string("{\"type\":\"") + type + "\",\"size\":" +
         internal::json_array(std::vector<double>{o.size.x(), o.size.y(), o.size.z()}) + ",\"radius\":" + internal::json_number(o.radius) +
         ",\"length\":" + internal::json_number(o.length) + ",\"moving\":" + (o.is_moving() ? "true" : "false") + "}";
  }
  s += "],\"dt\":" + internal::json_number(rec.dt) + ",\"frames\":" + std::to_string(rec.frames) + ",\"links\":" + std::to_string(rec.links) +
       ",\"time\":" + internal::json_array(rec.time, 4) + ",\"link_poses\":" + internal::json_array(rec.link_poses, 4) +
       ",\"obstacle_poses\":" + internal::json_array(rec.obstacle_poses, 4) + ",\"ee\":" + internal::json_array(rec.ee, 4) +
       ",\"step_times\":" + internal::json_array(rec.step_times, 3) + "}";
  return s;
}

}  // namespace fabrics
