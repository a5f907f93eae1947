/// \file
/// World: the obstacles around the robot (static or moving with constant twists), with closest
/// distance queries and a bounding-box broad phase. Frames: world = robot base frame. Units: SI.
#pragma once

#include <fabrics/world/obstacle.hpp>

#include <limits>
#include <vector>

namespace fabrics {

/// A set of obstacles and a clock. Adding validates each obstacle (a bad one is refused whole).
class World {
 public:
  World() = default;

  /// Adds \p o and returns its index. \throws Error naming the obstacle's index and field.
  int add(const Obstacle& o) {
    o.validate("World: obstacle " + std::to_string(obstacles_.size()));
    obstacles_.push_back(o);
    return static_cast<int>(obstacles_.size()) - 1;
  }
  /// Removes every obstacle (keeps the clock).
  void clear() { obstacles_.clear(); }
  /// Reserves room for \p n obstacles.
  void reserve(size_t n) { obstacles_.reserve(n); }
  /// The obstacles.
  [[nodiscard]] const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  /// Number of obstacles.
  [[nodiscard]] int size() const { return static_cast<int>(obstacles_.size()); }
  /// Obstacle \p i (mutable: e.g. to set a velocity); \throws Error if out of range.
  Obstacle& obstacle(int i) {
    if (i < 0 || i >= size()) throw Error("World: no obstacle " + std::to_string(i));
    return obstacles_[i];
  }
  /// True when some obstacle moves.
  [[nodiscard]] bool has_moving() const {
    for (const Obstacle& o : obstacles_)
      if (o.is_moving()) return true;
    return false;
  }
  /// Advances time by \p dt (s): moving obstacles follow their twists.
  void advance(double dt) {
    for (Obstacle& o : obstacles_) o.advance(dt);
    time_ += dt;
  }
  /// World time (s) since construction.
  [[nodiscard]] double time() const { return time_; }

  /// Signed distance from \p p to the nearest obstacle (+∞ when empty); \p which receives its index.
  [[nodiscard]] double distance(const Eigen::Vector3d& p, int* which = nullptr) const {
    double best = std::numeric_limits<double>::infinity();
    int arg = -1;
    for (int i = 0; i < size(); ++i) {
      if (obstacles_[i].aabb().squared_distance(p) >= best * best && best > 0) continue;  // broad phase
      const double d = obstacles_[i].signed_distance(p);
      if (d < best) {
        best = d;
        arg = i;
      }
    }
    if (which) *which = arg;
    return best;
  }

 private:
  std::vector<Obstacle> obstacles_;
  double time_ = 0.0;
};

}  // namespace fabrics
