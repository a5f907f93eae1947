/// \file
/// Procedural scenes of the thesis (section 3.4.1.2) and the rejection sampling of start and goal
/// (section 3.4.1.1), deterministic per seed on every platform (splitmix64, no std distributions).
/// Robot base frame, z up, the base at the origin; SI units.
///
/// Numbers the thesis gives are used as given (shelf level spacing 0.2–0.4 m; 10–12 flying cuboids in
/// a shell of radius 0.3–1.2 m with uniform orientations). Where it is silent the choice and its
/// reason are documented on the parameter.
#pragma once

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/world/clearance.hpp>
#include <fabrics/world/collision.hpp>
#include <fabrics/world/world.hpp>

#include <fabrics/core/random.hpp>

namespace fabrics {

/// The scenes' seeded generator: SplitMix64 plus random rotations.
class SceneRng : public SplitMix64 {
 public:
  using SplitMix64::SplitMix64;
  /// A uniformly distributed rotation (Shoemake's method).
  Eigen::Matrix3d rotation() {
    const double u1 = uniform(), u2 = 2 * M_PI * uniform(), u3 = 2 * M_PI * uniform();
    const Eigen::Quaterniond q(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                               std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3));
    return q.normalized().toRotationMatrix();
  }
  /// A uniformly distributed unit vector.
  Eigen::Vector3d direction() {
    const double z = uniform(-1, 1), a = 2 * M_PI * uniform(), r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(a), r * std::sin(a), z};
  }
};

/// Cuboid forest: vertically stretched cuboids on a perturbed grid, random yaw, none near the base.
struct ForestParams {
  double spacing = 0.35;       ///< Grid pitch (m): leaves gaps of 0.2–0.3 m the arm can pass.
  double extent = 1.05;        ///< Grid covers |x|, |y| ≤ extent (m): the Panda's reach is 0.855 m.
  double jitter = 0.06;        ///< Perturbation of each base position, uniform ±jitter (m).
  double keep = 0.6;           ///< Probability that a grid cell holds a cuboid.
  double side_min = 0.04, side_max = 0.1;    ///< Footprint side lengths (m).
  double height_min = 0.4, height_max = 1.2; ///< Heights (m): "vertically stretched".
  double base_clearance = 0.3; ///< No cuboid within this horizontal distance of the base (m).
};
/// Shelves: four tall shelves around the robot, level spacing 0.2–0.4 m (thesis).
struct ShelvesParams {
  double distance_min = 0.5, distance_max = 0.7;  ///< Base-to-shelf-front distance (m), within reach.
  double width = 0.8, depth = 0.3;  ///< Shelf width and depth (m).
  double height = 1.4;              ///< Shelf height (m): "tall".
  double level_min = 0.2, level_max = 0.4;  ///< Spacing between levels (m) (thesis).
  double board = 0.02;              ///< Board thickness (m).
};
/// Flying cuboids: 10–12 cuboids, positions in a shell 0.3–1.2 m, uniform orientations (thesis).
struct FlyingParams {
  int count_min = 10, count_max = 12;     ///< Number of cuboids (thesis).
  double radius_min = 0.3, radius_max = 1.2;  ///< Shell radii (m) (thesis).
  double side_min = 0.05, side_max = 0.25;    ///< Side lengths (m): "various dimensions".
  double min_height = 0.0;  ///< Centres below this z are redrawn: nothing to avoid under the base plane.
  double speed_max = 0.0;   ///< > 0: each cuboid moves at a random speed up to this (m/s), random direction.
};

/// A cuboid-forest world from \p rng.
inline World cuboid_forest(SceneRng& rng, const ForestParams& p = {}) {
  World w;
  const int n = static_cast<int>(std::floor(p.extent / p.spacing));
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j) {
      const double keep = rng.uniform();
      Eigen::Vector3d c(i * p.spacing + rng.uniform(-p.jitter, p.jitter), j * p.spacing + rng.uniform(-p.jitter, p.jitter), 0);
      const Eigen::Vector3d size(rng.uniform(p.side_min, p.side_max), rng.uniform(p.side_min, p.side_max),
                                 rng.uniform(p.height_min, p.height_max));
      const double yaw = rng.uniform(-M_PI, M_PI);
      if (keep > p.keep) continue;
      if (c.head<2>().norm() < p.base_clearance + 0.5 * size.head<2>().norm()) continue;
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      c.z() = 0.5 * size.z();
      X.translation() = c;
      w.add(Obstacle::box(size, X));
    }
  return w;
}

/// A four-shelves world from \p rng: one shelf facing the robot on each side (±x, ±y).
inline World shelves(SceneRng& rng, const ShelvesParams& p = {}) {
  World w;
  for (int side = 0; side < 4; ++side) {
    const double yaw = side * M_PI / 2;
    const double d = rng.uniform(p.distance_min, p.distance_max);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // Shelf frame: x away from the robot, front face at x = d.
    auto add = [&](const Eigen::Vector3d& size, const Eigen::Vector3d& centre) {
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.linear() = R;
      X.translation() = R * centre;
      w.add(Obstacle::box(size, X));
    };
    const double cx = d + 0.5 * p.depth;
    add({p.board, p.width, p.height}, {d + p.depth, 0, 0.5 * p.height});                      // back
    add({p.depth, p.board, p.height}, {cx, 0.5 * p.width, 0.5 * p.height});                     // sides
    add({p.depth, p.board, p.height}, {cx, -0.5 * p.width, 0.5 * p.height});
    for (double z = rng.uniform(p.level_min, p.level_max); z < p.height; z += rng.uniform(p.level_min, p.level_max))
      add({p.depth, p.width, p.board}, {cx, 0, z});                                             // levels
    add({p.depth, p.width, p.board}, {cx, 0, p.height});                                        // top
  }
  return w;
}

/// A flying-cuboids world from \p rng (moving when p.speed_max > 0).
inline World flying_cuboids(SceneRng& rng, const FlyingParams& p = {}) {
  World w;
  const int count = rng.integer(p.count_min, p.count_max);
  while (w.size() < count) {
    const Eigen::Vector3d c = rng.direction() * rng.uniform(p.radius_min, p.radius_max);
    const Eigen::Vector3d size(rng.uniform(p.side_min, p.side_max), rng.uniform(p.side_min, p.side_max),
                               rng.uniform(p.side_min, p.side_max));
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = rng.rotation();
    X.translation() = c;
    const Eigen::Vector3d v = rng.direction() * rng.uniform(0, p.speed_max);
    if (c.z() < p.min_height) continue;
    Obstacle o = Obstacle::box(size, X);
    o.v_WO = v;
    w.add(o);
  }
  return w;
}

/// Settings of start/goal rejection sampling.
struct SamplingParams {
  double clearance = 0.03;     ///< Minimum sphere–obstacle clearance of start and goal (m).
  double min_ee_height = 0.05; ///< Goal frame at least this high above the base plane (m).
  double min_goal_distance = 0.2;  ///< Start and goal frames at least this far apart (m): a real motion.
  int max_tries = 20000;       ///< Draws before giving up (then fabrics::Error).
};

namespace internal {
// A configuration uniform within the limits (continuous joints: ±π).
template <int N>
Vec<N> uniform_configuration(const RobotModel<N>& model, SceneRng& rng) {
  Vec<N> u;
  for (int i = 0; i < N; ++i) u[i] = rng.uniform();
  return model.configuration_at(u);
}
// With \p kin placed by forward kinematics: no moving sphere below the base plane, no self contact,
// and at least \p clearance from every obstacle, the base's spheres included (places the spheres).
template <int N>
bool free_at(const RobotModel<N>& model, KinematicsData<N>& kin, const CollisionChecker<N>& cc, const World& world, double clearance) {
  sphere_kinematics(model, kin);
  for (int s = 0; s < kin.sphere_centers.rows(); ++s)
    if (model.spheres[s].link >= 1 && kin.sphere_centers(s, 2) < model.spheres[s].radius) return false;  // below the floor
  if (cc.check_self(kin).any()) return false;
  return !(world.size() && sphere_clearance(model, kin, world, CollisionOptions{true}) < clearance);  // the base too: scenes leave it clear
}
}  // namespace internal

/// Draws a configuration uniformly within limits that is free of self contacts and at least
/// p.clearance from every obstacle (continuous joints: ±π).
template <int N>
Vec<N> sample_free_configuration(const RobotModel<N>& model, const World& world, SceneRng& rng,
                                 const SamplingParams& p = {}) {
  KinematicsData<N> kin(model);
  CollisionChecker<N> cc(model);
  for (int t = 0; t < p.max_tries; ++t) {
    const Vec<N> q = internal::uniform_configuration(model, rng);
    forward_kinematics(model, kin, q);
    if (!internal::free_at(model, kin, cc, world, p.clearance)) continue;
    return q;
  }
  throw Error("sample_free_configuration: no free configuration in " + std::to_string(p.max_tries) + " draws");
}

/// Rejection sampling of the thesis (3.4.1.1): two free configurations within limits; the second's
/// pose of \p frame is the goal. Returns a Problem named \p name.
template <int N>
Problem sample_problem(const RobotModel<N>& model, World world, const std::string& frame, SceneRng& rng,
                       const std::string& name, const SamplingParams& p = {}) {
  const int f = model.frame_index(frame);
  for (int t = 0; t < 1000; ++t) {
    const Vec<N> q0 = sample_free_configuration(model, world, rng, p);
    const Vec<N> q1 = sample_free_configuration(model, world, rng, p);
    KinematicsData<N> kin(model);
    forward_kinematics(model, kin, q1);
    const Eigen::Isometry3d goal = frame_pose(model, kin, f);
    forward_kinematics(model, kin, q0);
    const Eigen::Isometry3d start = frame_pose(model, kin, f);
    if (goal.translation().z() < p.min_ee_height || (goal.translation() - start.translation()).norm() < p.min_goal_distance)
      continue;
    Problem pr;
    pr.name = name;
    pr.world = std::move(world);
    pr.start.assign(q0.data(), q0.data() + N);
    pr.goal.frame = frame;
    pr.goal.X_BG = goal;
    pr.goal.configuration.assign(q1.data(), q1.data() + N);
    return pr;
  }
  throw Error("sample_problem '" + name + "': no start/goal pair met the distance and height conditions");
}

/// The "local minimum" family: a wall between start and goal. The goal frame is behind the wall
/// (and below its top, inside its width), the start frame in front of it, so the attractor's
/// straight pull presses the arm into the wall: pure fabrics stall there unless something lifts
/// the hand over or around it first. The wall stands on the base plane, facing the base at a random
/// heading. Not from the thesis (its families are above); it isolates the failure mode that
/// section 3.4 trains a policy to escape.
struct WallParams {
  double distance_min = 0.3, distance_max = 0.45;  ///< Base to the wall's near face (m): inside the reach.
  double thickness = 0.05;                           ///< Wall thickness (m).
  double width_min = 0.6, width_max = 1.0;           ///< Wall width (m).
  double height_min = 0.45, height_max = 0.7;        ///< Wall height above the base plane (m).
  double heading_max = M_PI;                         ///< Wall normal's heading uniform in ±heading_max (rad).
  double margin = 0.05;  ///< Goal/start frames at least this far behind/in front of the wall and below its top (m).
};

/// A wall problem named \p name: the wall of \p wp, a free start with \p frame in front of it and a
/// free goal configuration with \p frame behind it (rejection sampling as sample_problem, with the
/// frame's side tested before the contacts). \throws Error if no pair is found in 50·sp.max_tries draws.
template <int N>
Problem wall_problem(const RobotModel<N>& model, const std::string& frame, SceneRng& rng, const std::string& name,
                     const WallParams& wp = {}, const SamplingParams& sp = {}) {
  const int f = model.frame_index(frame);
  const double heading = rng.uniform(-wp.heading_max, wp.heading_max);
  const double near = rng.uniform(wp.distance_min, wp.distance_max), width = rng.uniform(wp.width_min, wp.width_max);
  const double height = rng.uniform(wp.height_min, wp.height_max);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = R * Eigen::Vector3d(near + 0.5 * wp.thickness, 0, 0.5 * height);
  World world;
  world.add(Obstacle::box(Eigen::Vector3d(wp.thickness, width, height), X));
  // Side of the wall a frame position is on: +1 behind, −1 in front, 0 neither (beside/above).
  auto side = [&](const Eigen::Vector3d& p_W) {
    const Eigen::Vector3d p = R.transpose() * p_W;
    if (std::abs(p.y()) > 0.5 * width - wp.margin || p.z() > height - wp.margin) return 0;
    if (p.x() > near + wp.thickness + wp.margin) return 1;
    if (p.x() < near - wp.margin) return -1;
    return 0;
  };
  KinematicsData<N> kin(model);
  CollisionChecker<N> cc(model);
  Vec<N> start, goal;
  bool have_start = false, have_goal = false;
  // Uniform draws within limits, classified by the frame's side first (cheap), checked for contacts
  // only when the side is still wanted: the same acceptance as sample_free_configuration.
  for (int t = 0; t < 50 * sp.max_tries && !(have_start && have_goal); ++t) {
    const Vec<N> q = internal::uniform_configuration(model, rng);
    forward_kinematics(model, kin, q);
    const Eigen::Vector3d p = frame_pose(model, kin, f).translation();
    const int s = side(p);
    const bool want = (s == 1 && !have_goal && p.z() >= sp.min_ee_height) || (s == -1 && !have_start);
    if (!want) continue;
    if (!internal::free_at(model, kin, cc, world, sp.clearance)) continue;
    if (s == 1) goal = q, have_goal = true;
    else start = q, have_start = true;
  }
  if (!(have_start && have_goal))
    throw Error("wall_problem '" + name + "': no start in front of and goal behind the wall in " + std::to_string(50 * sp.max_tries) + " draws");
  Problem pr;
  pr.name = name;
  pr.world = std::move(world);
  pr.start.assign(start.data(), start.data() + N);
  forward_kinematics(model, kin, goal);
  pr.goal.frame = frame;
  pr.goal.X_BG = frame_pose(model, kin, f);
  pr.goal.configuration.assign(goal.data(), goal.data() + N);
  return pr;
}

/// Names of the procedural families family_problem() draws.
inline const std::array<const char*, 5>& scene_families() {
  static const std::array<const char*, 5> names{"forest", "shelves", "flying", "flying-moving", "wall"};
  return names;
}

/// Problem \p index of \p family ("forest", "shelves", "flying", "flying-moving" — flying cuboids
/// drifting at up to 0.1 m/s — or "wall") drawn from the stream of \p seed, named \p name: the same
/// (seed, index) gives the same problem on every platform. A drawn scene that admits no free start
/// and goal (e.g. a cuboid through the fixed base links) is redrawn from the next stream, up to 100 times.
/// \throws Error for an unknown family or when 100 scenes fail.
template <int N>
Problem family_problem(const RobotModel<N>& model, const std::string& family, const std::string& frame, std::uint64_t seed,
                       std::uint64_t index, const std::string& name) {
  bool known = false;
  for (const char* f : scene_families()) known |= family == f;
  if (!known) throw Error("family_problem: unknown scene family '" + family + "' (forest, shelves, flying, flying-moving, wall)");
  for (std::uint64_t attempt = 0;; ++attempt) {
    SceneRng rng((seed * 1000003ull + index) * 1009ull + attempt);
    SamplingParams sp;
    sp.max_tries = 2000;
    try {
      if (family == "wall") return wall_problem(model, frame, rng, name, WallParams{}, sp);
      World w;
      if (family == "forest") w = cuboid_forest(rng);
      else if (family == "shelves") w = shelves(rng);
      else if (family == "flying") w = flying_cuboids(rng);
      else {
        FlyingParams p;
        p.speed_max = 0.1;  // slow drift (m/s): the arm moves about ten times faster
        w = flying_cuboids(rng, p);
      }
      return sample_problem(model, std::move(w), frame, rng, name, sp);
    } catch (const Error&) {
      if (attempt == 99) throw;
    }
  }
}

}  // namespace fabrics
