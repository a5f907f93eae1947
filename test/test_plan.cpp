// The planner beside the fabric (README "A planner beside the fabric"; built where OMPL is found):
// a plan through a narrow window, every state of it collision-free, an unreachable goal refused
// without fault, the time scaling within the limits, the follower's progress, and the planned
// rollouts of the evaluator reaching the goal behind the window.
#include <fabrics/plan/path.hpp>
#include <fabrics/plan/plan_evaluation.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/world/collision.hpp>

#include "common.hpp"

#include <catch2/catch.hpp>

#include <cstdio>
#include <random>

using namespace fabrics;

namespace {

/// The goal behind the window: the Panda reaching forward, the hand at about (0.73, 0, 0.43) m.
Vec<7> window_goal() {
  Vec<7> q;
  q << 0.0, 0.6, 0.0, -1.2, 0.0, 1.8, 0.785;
  return q;
}

/// Room (m) the window leaves around the arm's spheres at the goal: the joint-space straight line
/// from the ready pose hits the wall, and RRT-Connect finds the way through in well under a second
/// (at 10 cm it often needs more than 5 s: the classic narrow-passage weakness of sampling).
constexpr double kWindowMargin = 0.15;

/// Planning time (s) the tests give a planner: 5 s plain; under the sanitizers (about 25× slower
/// validity checks) 30 s, and only RRT-Connect, which stops at its first path (AIT* is anytime:
/// it would spend the whole budget).
constexpr double kPlanTime = test::kSanitized ? 30.0 : 5.0;

/// A 2 cm wall across x = 0.55 m (1.2 m wide, 1.2 m tall) with a window cut around the arm at the
/// goal configuration, \p margin (m) of room around its spheres: from the ready pose the arm must
/// thread its forearm and hand through the window.
World window_scene(const RobotModel<7>& m, double margin) {
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, window_goal());
  sphere_kinematics(m, kin);
  const double x0 = 0.54, x1 = 0.56;
  double ylo = 1e9, yhi = -1e9, zlo = 1e9, zhi = -1e9;
  for (int s = 0; s < kin.sphere_centers.rows(); ++s) {
    const Eigen::Vector3d c = kin.sphere_centers.row(s).transpose();
    const double r = m.spheres[static_cast<std::size_t>(s)].radius;
    if (c.x() + r < x0 || c.x() - r > x1) continue;  // the spheres that cross the wall's slab
    ylo = std::min(ylo, c.y() - r), yhi = std::max(yhi, c.y() + r);
    zlo = std::min(zlo, c.z() - r), zhi = std::max(zhi, c.z() + r);
  }
  ylo -= margin, yhi += margin, zlo -= margin, zhi += margin;
  World w;
  auto slab = [&](double ya, double yb, double za, double zb) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0.5 * (x0 + x1), 0.5 * (ya + yb), 0.5 * (za + zb));
    w.add(Obstacle::box(Eigen::Vector3d(x1 - x0, yb - ya, zb - za), X));
  };
  slab(-0.6, 0.6, zhi, 1.2);   // above the window
  slab(-0.6, 0.6, 0.0, zlo);   // below it
  slab(-0.6, ylo, zlo, zhi);   // left
  slab(yhi, 0.6, zlo, zhi);    // right
  return w;
}

/// Whether the evaluator's checks (FCL's, CollisionChecker) find any contact at \p q.
bool in_contact(const RobotModel<7>& m, const CollisionChecker<7>& cc, const World& w, const Vec<7>& q) {
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, q);
  sphere_kinematics(m, kin);
  return cc.check(kin, w).any();
}

/// The window problem as a problem-set entry: from the ready pose to the goal configuration's hand pose.
Problem window_problem(const RobotModel<7>& m, const World& w) {
  Problem p;
  p.name = "window";
  p.world = w;
  p.start.assign(m.q_neutral.data(), m.q_neutral.data() + 7);
  const Vec<7> g = window_goal();
  p.goal.configuration.assign(g.data(), g.data() + 7);
  p.goal.frame = m.frames[static_cast<std::size_t>(m.tip_frame)].name;
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, g);
  p.goal.X_BG = frame_pose(m, kin, m.tip_frame);
  return p;
}

}  // namespace

TEST_CASE("planner: a path through a window in a wall, every state of it collision-free", "[plan]") {
  const RobotModel<7> m = robots::panda();
  const World w = window_scene(m, kWindowMargin);
  const CollisionChecker<7> cc(m);
  const Vec<7> start = m.q_neutral, goal = window_goal();
  REQUIRE_FALSE(in_contact(m, cc, w, start));
  REQUIRE_FALSE(in_contact(m, cc, w, goal));
  bool straight_blocked = false;  // the problem is a passage: the joint-space straight line hits the wall
  for (int k = 0; k <= 200; ++k) straight_blocked |= in_contact(m, cc, w, start + (goal - start) * (k / 200.0));
  REQUIRE(straight_blocked);

  std::vector<PlannerKind> kinds{PlannerKind::kRrtConnect};
  if (!test::kSanitized) kinds.push_back(PlannerKind::kAitStar);
  for (const PlannerKind kind : kinds) {
    PlannerOptions opt;
    opt.planner = kind;
    opt.time = kPlanTime;
    opt.seed = 7;
    const std::vector<double> qg(goal.data(), goal.data() + 7);
    const PlanResult<7> r = plan_joint_path<7>(m, w, start, qg, Eigen::Isometry3d::Identity(), m.tip_frame, opt);
    INFO("planner " << static_cast<int>(kind) << ": " << r.message << ", " << r.planning_time << " s");
    REQUIRE(r.success);
    REQUIRE(r.path.size() >= 2);
    CHECK((r.path.front() - start).norm() < 1e-9);
    CHECK((r.path.back() - goal).norm() < 1e-9);
    CHECK(r.planning_time <= opt.time + 1.0 + (test::kSanitized ? 10.0 : 0.0));
    CHECK(r.length == Approx(path_length(r.path)));
    CHECK(r.length >= (goal - start).norm() - 1e-9);  // no path is shorter than the straight line
    // every state, at 1 mrad along each segment, passes the evaluator's collision check and the limits
    int checked = 0;
    for (std::size_t i = 1; i < r.path.size(); ++i) {
      const Vec<7> d = r.path[i] - r.path[i - 1];
      const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / 1e-3)));
      for (int k = 0; k <= n; ++k, ++checked) {
        const Vec<7> q = r.path[i - 1] + d * (static_cast<double>(k) / n);
        REQUIRE_FALSE(in_contact(m, cc, w, q));
        REQUIRE(((q - m.q_min).array() >= -1e-12).all());
        REQUIRE(((m.q_max - q).array() >= -1e-12).all());
      }
    }
    std::printf("planner %s through the window: %zu waypoints, %.2f rad, %.3f s, %d states checked\n",
                kind == PlannerKind::kAitStar ? "AIT*" : "RRT-Connect", r.path.size(), r.length, r.planning_time, checked);
  }
  // PlannerOptions::plan_to_pose: the given configuration is ignored, the path ends at a
  // collision-free IK solution of the goal's hand pose.
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, goal);
  const Eigen::Isometry3d X_goal = frame_pose(m, kin, m.tip_frame);
  PlannerOptions pose;
  pose.time = kPlanTime;
  pose.seed = 7;
  pose.plan_to_pose = true;
  const PlanResult<7> r = plan_joint_path<7>(m, w, start, std::vector<double>(goal.data(), goal.data() + 7), X_goal, m.tip_frame, pose);
  INFO(r.message);
  REQUIRE(r.success);
  CHECK((r.path.front() - start).norm() < 1e-9);
  forward_kinematics(m, kin, r.path.back());
  const Eigen::Isometry3d X_end = frame_pose(m, kin, m.tip_frame);
  CHECK((X_end.translation() - X_goal.translation()).norm() < 1e-3);
  CHECK(Eigen::AngleAxisd(X_end.linear().transpose() * X_goal.linear()).angle() < 1e-2);
  CHECK_FALSE(in_contact(m, cc, w, r.path.back()));
}

TEST_CASE("planner: nearest_turn keeps the pose and brings each joint within half a turn of the reference", "[plan]") {
  const RobotModel<6> ur = robots::ur5e();
  KinematicsData<6> kin(ur), kin_turned(ur);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  int moved = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Vec<6> u, v;
    for (int j = 0; j < 6; ++j) u[j] = u01(rng), v[j] = u01(rng);
    const Vec<6> q = ur.configuration_at(u), ref = ur.configuration_at(v), t = nearest_turn(ur, q, ref);
    forward_kinematics(ur, kin, q);
    forward_kinematics(ur, kin_turned, t);
    const Eigen::Isometry3d X = frame_pose(ur, kin, ur.tip_frame), Xt = frame_pose(ur, kin_turned, ur.tip_frame);
    REQUIRE((X.matrix() - Xt.matrix()).cwiseAbs().maxCoeff() < 1e-9);  // the same hand pose
    for (int j = 0; j < 6; ++j) {
      REQUIRE(t[j] >= ur.q_min[j]);
      REQUIRE(t[j] <= ur.q_max[j]);
      const double k = (t[j] - q[j]) / (2 * M_PI);
      REQUIRE(std::abs(k - std::round(k)) < 1e-12);  // whole turns
      REQUIRE(std::abs(t[j] - ref[j]) <= std::abs(q[j] - ref[j]) + 1e-12);  // never farther
      // within half a turn of ref wherever that equivalent lies within the ±2π limits
      const double best = q[j] - 2 * M_PI * std::round((q[j] - ref[j]) / (2 * M_PI));
      if (best >= ur.q_min[j] && best <= ur.q_max[j]) REQUIRE(std::abs(t[j] - ref[j]) <= M_PI + 1e-12);
    }
    moved += (t - q).norm() > 1.0;
  }
  CHECK(moved > 50);  // on the UR5e's ±2π joints most random pairs have a joint a turn nearer
  // The Panda's ranges are under a turn: nothing moves.
  const RobotModel<7> panda = robots::panda();
  const Vec<7> q = panda.q_neutral, ref = panda.q_max;
  CHECK(nearest_turn(panda, q, ref) == q);
}

TEST_CASE("planner: UR5e goal poses planned from random starts end within half a turn of them on every joint", "[plan]") {
  const RobotModel<6> ur = robots::ur5e();
  KinematicsData<6> kin(ur);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u01(0.2, 0.8);  // the middle of the ±2π ranges: every joint can turn either way
  PlannerOptions opt;
  opt.time = 0.5;
  opt.seed = 5;
  int planned = 0, turns_saved = 0;
  for (int trial = 0; trial < 12; ++trial) {
    Vec<6> u, v;
    for (int j = 0; j < 6; ++j) u[j] = u01(rng), v[j] = u01(rng);
    const Vec<6> start = ur.configuration_at(u), goal = ur.configuration_at(v);
    KinematicsData<6> check(ur);
    forward_kinematics(ur, check, start);
    sphere_kinematics(ur, check);
    if (self_spheres_overlap(ur, check)) continue;
    forward_kinematics(ur, kin, goal);
    const PlanResult<6> r = plan_joint_path<6>(ur, World(), start, {}, frame_pose(ur, kin, ur.tip_frame), ur.tip_frame, opt);
    if (!r.success) continue;
    ++planned;
    for (int j = 0; j < 6; ++j) {  // within half a turn wherever that equivalent angle lies within the limits
      const double q = r.path.back()[j], best = q - 2 * M_PI * std::round((q - start[j]) / (2 * M_PI));
      if (best >= ur.q_min[j] && best <= ur.q_max[j]) CHECK(std::abs(q - start[j]) <= M_PI + 1e-9);
    }
    turns_saved += (goal - start).cwiseAbs().maxCoeff() > M_PI;  // the goal's own configuration is a turn away somewhere
  }
  INFO(planned << " planned, " << turns_saved << " with the goal configuration more than half a turn away");
  CHECK(planned >= 8);
  CHECK(turns_saved >= 4);
}

TEST_CASE("planner: a goal inside an obstacle, or a start in one, is a failure with a message, not a fault", "[plan]") {
  const RobotModel<7> m = robots::panda();
  World w = window_scene(m, kWindowMargin);
  KinematicsData<7> kin(m);
  forward_kinematics(m, kin, window_goal());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = frame_pose(m, kin, m.tip_frame).translation();
  w.add(Obstacle::box(Eigen::Vector3d(0.1, 0.1, 0.1), X));  // a block around the goal's hand
  PlannerOptions opt;
  opt.time = 0.5;
  const Vec<7> goal = window_goal();
  const PlanResult<7> by_configuration =
      plan_joint_path<7>(m, w, m.q_neutral, std::vector<double>(goal.data(), goal.data() + 7), Eigen::Isometry3d::Identity(), m.tip_frame, opt);
  CHECK_FALSE(by_configuration.success);
  CHECK(by_configuration.path.empty());
  CHECK(by_configuration.message.find("goal") != std::string::npos);
  // a goal pose whose every IK solution puts the hand in the block: no goal region at all
  const PlanResult<7> by_pose = plan_joint_path<7>(m, w, m.q_neutral, {}, frame_pose(m, kin, m.tip_frame), m.tip_frame, opt);
  CHECK_FALSE(by_pose.success);
  CHECK_FALSE(by_pose.message.empty());
  // the start inside an obstacle
  World at_start = w;
  forward_kinematics(m, kin, m.q_neutral);
  X.translation() = frame_pose(m, kin, m.tip_frame).translation();
  at_start.add(Obstacle::box(Eigen::Vector3d(0.1, 0.1, 0.1), X));
  const PlanResult<7> from_inside = plan_joint_path<7>(m, at_start, m.q_neutral, {}, Eigen::Isometry3d::Identity(), m.tip_frame, opt);
  CHECK_FALSE(from_inside.success);
  CHECK(from_inside.message.find("start") != std::string::npos);
  // bad options are errors
  PlannerOptions bad;
  bad.time = 0;
  CHECK_THROWS_AS(plan_joint_path<7>(m, w, m.q_neutral, {}, Eigen::Isometry3d::Identity(), m.tip_frame, bad), Error);
  CHECK_THROWS_AS(planner_kind("rrt*"), Error);
}

TEST_CASE("planner: robot_sweep_bound bounds how far any sphere moves per radian", "[plan]") {
  const RobotModel<7> m = robots::panda();
  const double bound = robot_sweep_bound(m);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0), step(-1.0, 1.0);
  KinematicsData<7> a(m), b(m);
  double worst = 0;
  for (int t = 0; t < 2000; ++t) {
    Vec<7> uu, dq;
    for (int j = 0; j < 7; ++j) uu[j] = u(rng), dq[j] = step(rng);
    const Vec<7> q = m.configuration_at(uu);
    dq *= 1e-3 / dq.norm();
    forward_kinematics(m, a, q), sphere_kinematics(m, a);
    forward_kinematics(m, b, Vec<7>(q + dq)), sphere_kinematics(m, b);
    worst = std::max(worst, (a.sphere_centers - b.sphere_centers).rowwise().norm().maxCoeff() / 1e-3);
  }
  CHECK(worst <= bound);
  CHECK(worst > 0.2 * bound);  // and not uselessly loose
  std::printf("robot_sweep_bound(panda) = %.3f m/rad (worst of 2000 random steps %.3f m/rad); planner step %.4f rad\n", bound, worst,
              0.024 / bound);
}

TEST_CASE("planner: the time scaling starts and ends at rest, passes every waypoint and keeps the limits", "[plan]") {
  const RobotModel<7> m = robots::panda();
  const std::vector<Vec<7>> path{m.q_neutral, window_goal(), Vec<7>(0.5 * (m.q_neutral + window_goal()) + Vec<7>::Constant(0.2))};
  const double scale = 0.9;
  const TimedPath<7> tp(m, path, scale);
  REQUIRE(tp.duration() > 0);
  Vec<7> q, qd, qdd, q1, qd1, qdd1;
  const double h = 1e-4;
  double worst_v = 0, worst_a = 0, worst_j = 0;
  for (double t = 0; t <= tp.duration(); t += 0.01) {
    tp.sample(t, q, qd, qdd);
    tp.sample(t + h, q1, qd1, qdd1);
    worst_v = std::max(worst_v, (qd.array().abs() / m.qd_max.array()).maxCoeff());
    worst_a = std::max(worst_a, (qdd.array().abs() / m.qdd_max.array()).maxCoeff());
    if (t + h < tp.duration()) {
      worst_j = std::max(worst_j, ((qdd1 - qdd).array().abs() / h / m.qddd_max.array()).maxCoeff());
      CHECK((qd - (q1 - q) / h).norm() < 1e-3 * (1 + qd.norm()));  // qd is q's derivative
    }
  }
  CHECK(worst_v <= scale + 1e-9);
  CHECK(worst_a <= scale + 1e-6);
  CHECK(worst_j <= scale * 1.01);
  CHECK(worst_v > 0.5 * scale);  // and it moves about as fast as allowed
  tp.sample(0, q, qd, qdd);
  CHECK((q - path[0]).norm() < 1e-12);
  CHECK(qd.norm() < 1e-12);
  tp.sample(tp.duration(), q, qd, qdd);
  CHECK((q - path.back()).norm() < 1e-12);
  CHECK(qd.norm() == 0);
  CHECK_THROWS_AS(TimedPath<7>(m, {}), Error);
}

TEST_CASE("planner: the follower's carrot runs ahead along the path, never back, and ends at the goal", "[plan]") {
  const RobotModel<7> m = robots::panda();
  const std::vector<Vec<7>> path{m.q_neutral, window_goal()};
  PathFollower<7> f(path, 0.3);
  const Vec<7> d = (window_goal() - m.q_neutral).normalized();
  const Vec<7> c0 = f.update(m.q_neutral);
  CHECK((c0 - (m.q_neutral + 0.3 * d)).norm() < 1e-9);
  const Vec<7> c1 = f.update(m.q_neutral + 0.5 * d);
  CHECK(f.progress() == Approx(0.5));
  CHECK((c1 - (m.q_neutral + 0.8 * d)).norm() < 1e-9);
  (void)f.update(m.q_neutral);  // the arm pushed back: the progress stays
  CHECK(f.progress() == Approx(0.5));
  CHECK_FALSE(f.at_end());
  const Vec<7> c2 = f.update(window_goal());
  CHECK((c2 - window_goal()).norm() < 1e-12);
  CHECK(f.at_end());
}

TEST_CASE("planner: planned rollouts reach the goal behind the window without contact", "[plan]") {
  const RobotModel<7> m = robots::panda();
  const Problem p = window_problem(m, window_scene(m, kWindowMargin));
  EvalOptions opt;
  PlannerOptions popt;
  popt.time = kPlanTime;
  popt.seed = 7;
  for (const PlanExecution exec : {PlanExecution::kTimeScaling, PlanExecution::kFabric}) {
    const PlannedResult<7> r = evaluate_planned<7>(m, FabricParams{}, p, opt, popt, exec);
    INFO((exec == PlanExecution::kFabric ? "planner + fabric" : "time-scaled path") << ": " << r.plan.message << ", final error "
         << r.result.final_position_error << " m, " << r.result.final_angle_error << " rad");
    REQUIRE(r.plan.success);
    CHECK(r.result.success_strict);
    CHECK_FALSE(r.result.collision_world);
    CHECK_FALSE(r.result.collision_self);
    CHECK(r.result.reaction_time == r.plan.planning_time);
    std::printf("%s through the window: goal at %.2f s, plan %.3f s\n", exec == PlanExecution::kFabric ? "planner + fabric" : "time-scaled path",
                r.result.time_to_goal, r.plan.planning_time);
  }
}
