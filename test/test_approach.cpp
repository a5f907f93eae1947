// The final approach near obstacles (README "Reaching goals near obstacles"): the goal approach's
// distance map and guard relief, a hand reaching a goal 5 mm from a box face, allowed contacts,
// the mounted base, and the evaluation's error distribution.
#include "controller_common.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/sim/evaluation.hpp>
#include <fabrics/world/collision.hpp>

#include <catch2/catch.hpp>

#include <cstdio>

using namespace fabrics;
using namespace fabrics::test;

namespace {

/// A goal configuration with the hand pointing down in front of the robot.
Vec<7> goal_configuration() {
  Vec<7> q;
  q << 0.1, 0.35, -0.1, -2.0, 0.05, 2.35, 0.8;
  return q;
}

/// A block under the hand at \p q: its top face is \p gap below the lowest sphere of the hand's link.
World block_under_hand(const RobotModel<7>& m, const Vec<7>& q, double gap) {
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, q);
  sphere_kinematics(m, kin);
  double low = 1e9, x = 0, y = 0;
  for (int s = 0; s < kin.sphere_centers.rows(); ++s) {
    if (m.spheres[s].link != 6) continue;
    const double z = kin.sphere_centers(s, 2) - m.spheres[s].radius;
    if (z < low) low = z, x = kin.sphere_centers(s, 0), y = kin.sphere_centers(s, 1);
  }
  const double top = low - gap;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(x, y, 0.5 * top);
  World w;
  w.add(Obstacle::box(Eigen::Vector3d(0.3, 0.3, top), X));
  return w;
}

struct Rollout {
  bool reached = false;      // 1 cm / 15° at some tick
  double final_error = 0;    // position error at the end (m)
  double min_clearance = 1e9;  // smallest sphere–obstacle distance of the fabric state (m)
  int contacts = 0;          // ticks with a world contact (FCL)
};

Rollout roll_out(const RobotModel<7>& m, const World& w, const Eigen::Isometry3d& goal, const FabricParams& p, const Vec<7>* q_goal,
                 double seconds) {
  FabricController<7> fabric(m, p);
  fabric.set_world(w);
  fabric.set_goal(goal);
  if (q_goal) fabric.set_approach_configuration(*q_goal);
  FabricState<7> s;
  s.q = m.q_neutral;
  KinematicsData<7> kin(m);
  CollisionChecker<7> cc(m);
  Rollout r;
  for (int k = 0; k < static_cast<int>(seconds * 60); ++k) {
    s = fabric.step(s, kDt);
    forward_kinematics(m, kin, s.q);
    sphere_kinematics(m, kin);
    r.contacts += cc.check_world(kin, w).any();
    r.min_clearance = std::min(r.min_clearance, sphere_clearance(m, kin, w));
    const Eigen::Isometry3d X = frame_pose(m, kin, m.tip_frame);
    r.reached |= at_goal(X, goal);
    r.final_error = (X.translation() - goal.translation()).norm();
  }
  return r;
}

}  // namespace

TEST_CASE("goal approach map: value, slope and bend match finite differences, wall and shift kept", "[approach][fd]") {
  const double knee = 0.004, offset = 0.25, h = 1e-7;
  auto f = [&](double d) {
    const PairRelief r = goal_approach_map(d, 0.0, knee, offset);
    return r.slope * d + r.offset;
  };
  for (double d : {-0.002, 0.0005, 0.001, 0.002, 0.003, 0.0039, 0.004, 0.01, 0.2}) {
    const double dd = 0.3;
    const PairRelief r = goal_approach_map(d, dd, knee, offset);
    const double slope_fd = (f(d + h) - f(d - h)) / (2 * h);
    const double curv_fd = (f(d + 1e-5) - 2 * f(d) + f(d - 1e-5)) / 1e-10;
    INFO("d = " << d);
    if (std::abs(d - knee) > 1e-6 && std::abs(d) > 1e-6) {  // the curvature jumps at the ends of the blend (C¹ map)
      CHECK(r.slope == Approx(slope_fd).epsilon(1e-6));
      CHECK(r.bend == Approx(curv_fd * dd * dd).epsilon(1e-4).margin(1e-6));
    }
    CHECK(r.slope >= 1.0);  // monotone: the map never reorders distances
  }
  CHECK(f(0.0) == Approx(0.0).margin(1e-15));           // the wall stays at contact
  CHECK(f(-0.003) == Approx(-0.003));                   // and inside it
  CHECK(f(knee) == Approx(knee + offset));              // at the goal's clearance: moved out by offset
  CHECK(f(0.1) == Approx(0.1 + offset));
  CHECK(goal_approach_map(1e-9, 0, knee, offset).slope == Approx(1.0).epsilon(1e-4));   // C¹ at contact
  CHECK(goal_approach_map(knee * (1 - 1e-9), 0, knee, offset).slope == Approx(1.0).epsilon(1e-4));  // and at the knee
}

TEST_CASE("guard with relief: it keeps the geometric distance min(margin, keep) clear, in the row's own units",
          "[approach][guard]") {
  const Vec<7> bound = Vec<7>::Constant(10.0);
  GuardParams gp;
  // the same geometric pair (d = 6 mm, approaching at 0.2 m/s) three ways: plain, moved out, scaled
  const double d = 0.006, dd = -0.2;
  Vec<7> J = Vec<7>::Zero();
  J[0] = 0.5;
  auto need = [&](const PairBatch<7>& b) {
    ClearanceGuardData<7> g;
    g.reserve(4);
    guard_gather(g, b, kDt, bound, gp);
    REQUIRE(g.pairs.size() == 1);
    return g.pairs[0].need;
  };
  PairBatch<7> plain(4), moved(4), scaled(4);
  plain.row(plain.push(d, dd, 0.0)) = J.transpose();
  PairRelief shift;
  shift.offset = 0.2;
  shift.keep = gp.margin;  // the same margin: the same constraint as the plain pair
  moved.row(moved.push(d + 0.2, dd, 0.0, shift)) = J.transpose();
  PairRelief steep;
  steep.slope = 3.0;
  steep.offset = 0.01;
  steep.keep = gp.margin;
  scaled.row(scaled.push(3.0 * d + 0.01, 3.0 * dd, 0.0, steep)) = 3.0 * J.transpose();
  CHECK(need(moved) == Approx(need(plain)));
  CHECK(need(scaled) == Approx(3.0 * need(plain)));  // J q̈ ≥ need on a row three times as long
  // a lower keep asks for less braking: the pair may come closer
  PairBatch<7> relieved(4);
  PairRelief low = shift;
  low.keep = 0.002;
  relieved.row(relieved.push(d + 0.2, dd, 0.0, low)) = J.transpose();
  CHECK(need(relieved) < need(plain));
  // a pair clear of even the relieved margin is not gathered
  PairBatch<7> far(4);
  far.row(far.push(0.3, 0.0, 0.0, low)) = J.transpose();
  ClearanceGuardData<7> g;
  g.reserve(4);
  guard_gather(g, far, kDt, bound, gp);
  CHECK(g.pairs.empty());
}

TEST_CASE("goal approach: the hand reaches a goal 5 mm above a block without touching it", "[approach][reach]") {
  const RobotModel<7>& m = bundled_panda();
  const Vec<7> q_goal = goal_configuration();
  const World w = block_under_hand(m, q_goal, 0.005);
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, q_goal);
  sphere_kinematics(m, kin);
  REQUIRE(sphere_clearance(m, kin, w) == Approx(0.005).margin(1e-9));  // the goal's own clearance: 5 mm
  const Eigen::Isometry3d goal = frame_pose(m, kin, m.tip_frame);

  for (bool with_configuration : {false, true}) {
    const Rollout r = roll_out(m, w, goal, FabricParams{}, with_configuration ? &q_goal : nullptr, 20.0);
    std::printf("approach (%s): reached %s, final error %.4f m, min clearance %.4f m\n",
                with_configuration ? "goal configuration" : "goal pose", r.reached ? "yes" : "no", r.final_error, r.min_clearance);
    CHECK(r.reached);
    CHECK(r.contacts == 0);
    CHECK(r.min_clearance > 0.0);
    CHECK(r.min_clearance < GuardParams{}.margin);  // it came closer than the guard's margin: the relief acted
  }
  // without the approach the barriers and the 1 cm margin hold the hand off the same goal
  FabricParams off;
  off.obstacle.approach.enabled = false;
  const Rollout r = roll_out(m, w, goal, off, &q_goal, 20.0);
  std::printf("approach off: reached %s, final error %.4f m, min clearance %.4f m\n", r.reached ? "yes" : "no", r.final_error, r.min_clearance);
  CHECK_FALSE(r.reached);
  CHECK(r.min_clearance > 0.8 * GuardParams{}.margin);
}

TEST_CASE("goal approach: away from the goal every pair keeps the barrier and the margin", "[approach][collision]") {
  // The same block, the goal 20 cm above the hand's position over it: the spheres never come near
  // their goal positions while near the block, so nothing is relieved and the margin holds.
  const RobotModel<7>& m = bundled_panda();
  const Vec<7> q_goal = goal_configuration();
  const World w = block_under_hand(m, q_goal, 0.005);
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, q_goal);
  Eigen::Isometry3d goal = frame_pose(m, kin, m.tip_frame);
  goal.translation().z() += 0.2;
  FabricController<7> fabric(m);
  fabric.set_world(w);
  fabric.set_goal(goal);
  CHECK(fabric.obstacles().goal_spheres() > 0);  // the hand's spheres have goal positions
  FabricState<7> s;
  s.q = m.q_neutral;
  double relief = 0;
  for (int k = 0; k < 10 * 60; ++k) {
    s = fabric.step(s, kDt);
    for (int i = 0; i < static_cast<int>(m.spheres.size()); ++i)
      if (fabric.diagnostics().components.min_clearance < 0.05) relief = std::max(relief, fabric.obstacles().approach_weight(i));
  }
  forward_kinematics(m, kin, s.q);
  sphere_kinematics(m, kin);
  CHECK(sphere_clearance(m, kin, w) > 0.05);
  CHECK(relief == 0.0);
  fabric.obstacle_repulsion().clear_goal();
  CHECK(fabric.obstacles().goal_spheres() == 0);
  FabricParams bad;
  bad.obstacle.approach.outer_radius = 0.01;  // below inner_radius
  CHECK_THROWS_WITH(FabricController<7>(m, bad), Catch::Contains("outer_radius"));
  bad = FabricParams{};
  bad.obstacle.approach.min_clearance = 0;
  CHECK_THROWS_WITH(FabricController<7>(m, bad), Catch::Contains("min_clearance"));
}

TEST_CASE("allowed contact: an allowed obstacle is neither repelled nor a collision, the problem set carries it",
          "[approach][allowed]") {
  const RobotModel<7>& m = bundled_panda();
  const Vec<7> q = goal_configuration();
  World w = block_under_hand(m, q, -0.01);  // the hand 1 cm inside the block
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, q);
  sphere_kinematics(m, kin);
  CollisionChecker<7> cc(m);
  REQUIRE(cc.check_world(kin, w).world_contacts > 0);
  w.obstacle(0).allow_contact(6);  // the hand's link
  CHECK(cc.check_world(kin, w).world_contacts == 0);
  CHECK(sphere_clearance(m, kin, w) > 0);  // the hand's spheres are not measured against it
  FabricController<7> fabric(m);
  fabric.set_world(w);
  FabricState<7> s;
  s.q = q;
  (void)fabric.step(s, kDt);
  for (int k = 0; k < fabric.obstacles().pairs().size(); ++k) CHECK(fabric.obstacles().pairs().geometric_x(k) > 0);

  // the problem-set format: a list of link names, or true for every link
  const std::string text = R"({"robot": "panda", "problems": [{"name": "grasp", "start": [0, -0.78, 0, -2.36, 0, 1.57, 0.78],
      "obstacles": [{"type": "box", "size": [0.1, 0.1, 0.1], "position": [0.5, 0, 0.05], "allowed_contact": ["panda_hand", "panda_leftfinger"]},
                    {"type": "sphere", "radius": 0.05, "position": [0.5, 0.3, 0.3], "allowed_contact": true},
                    {"type": "sphere", "radius": 0.05, "position": [0.5, -0.3, 0.3]}],
      "goal": {"frame": "panda_hand", "position": [0.5, 0, 0.3], "quaternion_wxyz": [0, 1, 0, 0]}}]})";
  const ProblemSet set = parse_problem_set(text, "grasp.json");
  REQUIRE(set.problems[0].allowed_contacts.size() == 2);
  set.validate(m);
  World resolved = set.problems[0].world;
  apply_allowed_contacts(m, set.problems[0], resolved);
  CHECK(resolved.obstacles()[0].allows_contact(6));
  CHECK_FALSE(resolved.obstacles()[0].allows_contact(5));
  CHECK(resolved.obstacles()[1].allowed_contact == Obstacle::kAllLinks);
  CHECK(resolved.obstacles()[2].allowed_contact == 0);
  const ProblemSet again = parse_problem_set(to_json(set), "again.json");  // round trip
  REQUIRE(again.problems[0].allowed_contacts.size() == 2);
  CHECK(again.problems[0].allowed_contacts[0].links == set.problems[0].allowed_contacts[0].links);
  CHECK(again.problems[0].allowed_contacts[1].all_links);

  std::string unknown = text;
  unknown.replace(unknown.find("panda_leftfinger"), 16, "panda_nofinger");
  CHECK_THROWS_WITH(parse_problem_set(unknown, "u.json").validate(m),
                    Catch::Contains("grasp") && Catch::Contains("obstacles[0].allowed_contact") && Catch::Contains("panda_nofinger"));
  std::string bad = text;
  bad.replace(bad.find("true"), 4, "3");
  CHECK_THROWS_WITH(parse_problem_set(bad, "b.json"), Catch::Contains("b.json") && Catch::Contains("obstacles[1]") &&
                                                          Catch::Contains("allowed_contact"));
}

TEST_CASE("mounted base: the plate the robot stands on is not a collision unless asked", "[approach][base]") {
  const RobotModel<7>& m = bundled_panda();
  World w;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0, 0, -0.01);
  w.add(Obstacle::box(Eigen::Vector3d(1.0, 1.0, 0.04), X));  // a plate whose top is 1 cm above the base frame
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, m.q_neutral);
  sphere_kinematics(m, kin);
  CollisionChecker<7> counted(m, CollisionOptions{true});
  REQUIRE(counted.check_world(kin, w).world_contacts > 0);  // the base's spheres touch it
  CHECK(CollisionChecker<7>(m).check_world(kin, w).world_contacts == 0);
  CHECK(sphere_clearance(m, kin, w) > 0);

  // a problem on the plate: reached without a collision by default; with base contacts counted it
  // is a collision at the first tick
  Problem p;
  p.name = "mounted";
  p.world = w;
  p.start.assign(m.q_neutral.data(), m.q_neutral.data() + 7);
  p.goal.frame = m.frames[m.tip_frame].name;
  forward_kinematics(m, kin, m.q_neutral);
  p.goal.X_BG = frame_pose(m, kin, m.tip_frame);
  p.goal.X_BG.translation() += Eigen::Vector3d(0.05, 0.05, -0.05);
  EvalOptions opt;
  opt.time_limit = 8.0;
  const ProblemResult r = evaluate_problem(m, FabricParams{}, p, opt);
  CHECK_FALSE(r.collision_world);
  CHECK(r.success_strict);
  opt.contacts.base_contacts = true;
  const ProblemResult c = evaluate_problem(m, FabricParams{}, p, opt);
  CHECK(c.collision_world);
  CHECK(c.duration < 0.05);
}

TEST_CASE("summarize: the final error distribution's median and 90th percentile", "[approach][eval]") {
  std::vector<ProblemResult> rs(10);
  for (int i = 0; i < 10; ++i) {
    rs[i].final_position_error = 0.01 * (i + 1);  // 1..10 cm, shuffled below
    rs[i].final_angle_error = 0.1 * (10 - i);
  }
  std::swap(rs[0], rs[7]);
  const EvalSummary s = summarize(rs);
  CHECK(s.final_position_error == Approx(0.055));
  CHECK(s.final_position_error_p90 == Approx(0.091));  // linear between the 9th and 10th of 10
  CHECK(s.final_angle_error == Approx(0.55));
  CHECK(s.final_angle_error_p90 == Approx(0.91));
}
