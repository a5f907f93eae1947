// FabricController<7> on the bundled Panda: free-space reaching, limits never exceeded, collision-free
// rollouts in hand-made scenes, stability, a moving obstacle, bad input, no allocation.
#include "controller_common.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/world/collision.hpp>

#include <catch2/catch.hpp>

#include <cstdio>

using namespace fabrics;
using namespace fabrics::test;

namespace {


World scene(const std::string& name) {
  World w;
  auto box = [&](Eigen::Vector3d size, Eigen::Vector3d p) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = p;
    w.add(Obstacle::box(size, X));
  };
  if (name == "wall") {
    box({0.04, 0.6, 0.35}, {0.45, 0.0, 0.175});
  } else if (name == "table") {
    box({0.5, 0.8, 0.03}, {0.55, 0.0, 0.3});
  } else if (name == "gap") {
    box({0.3, 0.04, 0.6}, {0.5, 0.12, 0.3});
    box({0.3, 0.04, 0.6}, {0.5, -0.12, 0.3});
  } else if (name == "shelf") {
    box({0.3, 0.6, 0.02}, {0.65, 0.0, 0.2});
    box({0.3, 0.6, 0.02}, {0.65, 0.0, 0.55});
    box({0.02, 0.6, 0.37}, {0.81, 0.0, 0.375});
  }
  return w;
}

}  // namespace

TEST_CASE("free space: seeded random reachable goals reached to 1 cm / 15 deg within 10 s", "[controller][reach]") {
  const RobotModel<7>& m = bundled_panda();
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  // The same 500 goals twice: the fabric alone (set_goal), and with the IK posture
  // (set_goal_with_posture: a joint-space forcing toward an IK solution of the goal pose). Under
  // the sanitizers the first 40 goals, with thresholds one or two goals looser.
  for (const bool posture : {false, true}) {
    Rng rng(501);
    const int goals = sized(500, 40);
    int reached = 0, solved = 0, self_collided = 0;
    for (int g = 0; g < goals; ++g) {
      random_free_configuration(rng, cc, kin);
      FabricController<7> fabric(m);
      const Eigen::Isometry3d G = frame_pose(m, kin, m.tip_frame);
      FabricState<7> s;
      s.q = m.q_neutral;
      if (posture) {
        const IkResult<7> ik = fabric.set_goal_with_posture(G, s.q);
        solved += ik.success;
        if (ik.success) {  // the posture has the goal pose, inside the limits
          KinematicsData<7> k2(m);
          forward_kinematics(m, k2, ik.q);
          CHECK((frame_pose(m, k2, m.tip_frame).translation() - G.translation()).norm() < 1e-3);
          CHECK((ik.q - m.q_min).minCoeff() >= 0);
          CHECK((m.q_max - ik.q).minCoeff() >= 0);
        }
      } else {
        fabric.set_goal(G);
      }
      bool collided = false;
      for (int k = 0; k < 600; ++k) {
        s = fabric.step(s, kDt);
        forward_kinematics(m, kin, s.q);
        sphere_kinematics(m, kin);
        collided |= cc.check_self(kin).any();
        if (at_goal(ee_pose(m, s.q), G)) {
          ++reached;
          break;
        }
      }
      self_collided += collided;
    }
    const double rate = static_cast<double>(reached) / goals;
    std::printf("free-space reach rate (%s): %d / %d = %.1f %% (IK solved %d, self-collided %d)\n",
                posture ? "set_goal_with_posture" : "set_goal", reached, goals, 100 * rate, solved, self_collided);
    if (posture) {
      CHECK(rate >= (kSanitized ? 0.9 : 0.95));  // the target; measured 96.8 %
      CHECK(solved >= goals - goals / 50);
    } else {
      CHECK(rate >= (kSanitized ? 0.65 : 0.75));  // the fabric alone: measured 79.6 % (local minima; see the README)
    }
    CHECK(self_collided <= 2);  // measured 2 (fabric alone) and 0 (with the posture)
  }
}

TEST_CASE("solve_ik: converges inside the limits, deterministic, refuses bad input", "[controller][ik]") {
  const RobotModel<7>& m = bundled_panda();
  KinematicsData<7> kin(m);
  Rng rng(503);
  int solved = 0;
  for (int t = 0; t < 50; ++t) {
    Vec<7> q;
    for (int i = 0; i < 7; ++i) q[i] = uniform(rng, m.q_min[i] + 0.1, m.q_max[i] - 0.1);
    forward_kinematics(m, kin, q);
    const Eigen::Isometry3d G = frame_pose(m, kin, m.tip_frame);
    const IkResult<7> r = solve_ik(m, m.tip_frame, G, m.q_neutral);
    solved += r.success;
    forward_kinematics(m, kin, r.q);
    const Eigen::Isometry3d X = frame_pose(m, kin, m.tip_frame);
    if (r.success) {
      CHECK((X.translation() - G.translation()).norm() <= 1e-4);
      CHECK(Eigen::AngleAxisd(X.linear().transpose() * G.linear()).angle() <= 1e-3);
    }
    CHECK(r.position_error == Approx((X.translation() - G.translation()).norm()).margin(1e-12));
    CHECK((r.q - m.q_min).minCoeff() >= 0.05 - 1e-12);  // limit_margin
    CHECK((m.q_max - r.q).minCoeff() >= 0.05 - 1e-12);
    const IkResult<7> again = solve_ik(m, m.tip_frame, G, m.q_neutral);
    CHECK(again.q == r.q);  // same seed, same answer
  }
  CHECK(solved >= 48);
  // The seed's own solution wins when it converges: a goal at the seed's pose returns the seed.
  forward_kinematics(m, kin, m.q_neutral);
  const IkResult<7> at_seed = solve_ik(m, m.tip_frame, frame_pose(m, kin, m.tip_frame), m.q_neutral);
  CHECK(at_seed.success);
  CHECK(at_seed.starts == 1);
  CHECK((at_seed.q - m.q_neutral).norm() < 1e-9);
  // An unreachable goal: no success, the best attempt reported with its (large) error.
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3, 0, 0);
  const IkResult<7> miss = solve_ik(m, m.tip_frame, far, m.q_neutral);
  CHECK_FALSE(miss.success);
  CHECK(miss.position_error > 1.5);
  // The accept callback can reject every solution.
  CHECK_FALSE(solve_ik(m, m.tip_frame, frame_pose(m, kin, m.tip_frame), m.q_neutral, {}, [](const Vec<7>&) { return false; }).success);
  CHECK_THROWS_WITH(solve_ik(m, 99, far, m.q_neutral), Catch::Contains("frame"));
  CHECK_THROWS_WITH(solve_ik(m, m.tip_frame, far, Vec<7>(Vec<7>::Constant(std::nan("")))), Catch::Contains("seed"));
  IkOptions bad;
  bad.damping = 0;
  CHECK_THROWS_WITH(solve_ik(m, m.tip_frame, far, m.q_neutral, bad), Catch::Contains("IkOptions"));
}

TEST_CASE("limits: position, velocity, acceleration and jerk are never exceeded", "[controller][limits]") {
  const RobotModel<7>& m = bundled_panda();
  Rng rng(502);
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  const Vec<7> abound = acceleration_bound(m, kDt);
  double worst_q = 0, worst_v = 0, worst_a = 0, worst_j = 0;
  for (int r = 0; r < sized(100, 2); ++r) {  // 100 runs of 10⁴ steps (2 under the sanitizers)
    World w;
    for (int o = 0; o < 3; ++o) {
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = Eigen::Vector3d(uniform(rng, 0.3, 0.8), uniform(rng, -0.5, 0.5), uniform(rng, 0.0, 0.8));
      w.add(Obstacle::sphere(uniform(rng, 0.03, 0.1), X.translation()));
    }
    FabricController<7> fabric(m);
    fabric.set_world(w);
    FabricState<7> s;
    s.q = m.q_neutral;
    Vec<7> last_qdd = Vec<7>::Zero();
    for (int k = 0; k < 10000; ++k) {
      if (k % 600 == 0) {  // a new random goal every 10 s, and a random joint target
        random_free_configuration(rng, cc, kin);
        fabric.set_goal(frame_pose(m, kin, m.tip_frame));
        Vec<7> qt;
        for (int i = 0; i < 7; ++i) qt[i] = uniform(rng, m.q_min[i], m.q_max[i]);
        fabric.set_joint_target(qt);
      }
      s = fabric.step(s, kDt);
      worst_q = std::max(worst_q, std::max((s.q - m.q_max).maxCoeff(), (m.q_min - s.q).maxCoeff()));
      worst_v = std::max(worst_v, (s.qd.cwiseAbs() - m.qd_max).maxCoeff());
      worst_a = std::max(worst_a, (s.qdd.cwiseAbs() - m.qdd_max).maxCoeff());
      worst_j = std::max(worst_j, (((s.qdd - last_qdd) / kDt).cwiseAbs() - m.qddd_max).maxCoeff());
      CHECK((s.qdd.cwiseAbs() - abound).maxCoeff() <= 1e-9);
      last_qdd = s.qdd;
    }
  }
  CHECK(worst_q <= 0);
  CHECK(worst_v <= 0);
  CHECK(worst_a <= 0);
  CHECK(worst_j <= 1e-6);
}

TEST_CASE("hand-made scenes: collision-free, and the goal reached where the fabric can reach it", "[controller][collision]") {
  const RobotModel<7>& m = bundled_panda();
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  struct Case {
    std::string name;
    Eigen::Isometry3d goal;
    bool posture;  // set_goal_with_posture (else set_goal)
    bool reach;    // must reach 1 cm / 15°; otherwise it must end at least 10 cm nearer the goal
  };
  // The wall's goal is reachable over the wall. The table's goal lies under the table top, the gap's
  // and the shelf's between boards: a reactive fabric stops at the obstacle there (a local minimum,
  // 0.12–0.32 m off in the runs so far), with or without a posture (the output says whether IK found
  // one), so those must make progress.
  std::vector<Case> cases;
  for (bool posture : {false, true}) {
    cases.push_back({"wall", down({0.62, 0.0, 0.3}), posture, true});
    cases.push_back({"table", down({0.5, 0.1, 0.15}), posture, false});
    cases.push_back({"gap", down({0.5, 0.0, 0.25}), posture, false});
    cases.push_back({"shelf", down({0.62, 0.0, 0.4}), posture, false});
  }
  for (const Case& c : cases) {
    const World w = scene(c.name);
    FabricController<7> fabric(m);
    fabric.set_world(w);
    FabricState<7> s;
    s.q = m.q_neutral;
    bool ik = false;
    if (c.posture) {
      ik = fabric.set_goal_with_posture(c.goal, s.q).success;
    } else {
      fabric.set_goal(c.goal);
    }
    const double start_error = (ee_pose(m, s.q).translation() - c.goal.translation()).norm();
    int colliding = 0;
    double min_clearance = 1e9;
    bool reached = false;
    for (int k = 0; k < 20 * 60; ++k) {
      s = fabric.step(s, kDt);
      forward_kinematics(m, kin, s.q);
      sphere_kinematics(m, kin);
      colliding += cc.check_world(kin, w).any();
      min_clearance = std::min(min_clearance, fabric.diagnostics().components.min_clearance);
      reached |= at_goal(ee_pose(m, s.q), c.goal);
    }
    const double error = (ee_pose(m, s.q).translation() - c.goal.translation()).norm();
    std::printf("scene %-5s (%s): reached %s, error %.3f -> %.3f m, min clearance %.3f m\n", c.name.c_str(),
                c.posture ? (ik ? "posture, IK solved" : "posture, no IK solution") : "set_goal", reached ? "yes" : "no", start_error,
                error, min_clearance);
    CHECK(colliding == 0);
    if (c.reach) {
      CHECK(reached);
    } else {
      CHECK(error < start_error - 0.1);
    }
  }
}

TEST_CASE("stability: with the limiter off, H_e + psi never increases", "[controller][theorem]") {
  const RobotModel<7>& m = bundled_panda();
  FabricParams p;
  p.control.limit_acceleration = false;  // the theorem is about the fabric itself: no (Mₑ + αI) rule
  p.control.enforce_state_limits = false;  // and no velocity clamp (which would hold the arm at speed)
  p.control.guard.enabled = false;     // nor the clearance guard
  FabricController<7> fabric(m, p);
  Eigen::Isometry3d G = ee_pose(m, m.q_neutral);
  G.translation() += Eigen::Vector3d(0.1, 0.15, -0.1);
  fabric.set_goal(G);
  FabricState<7> s;
  s.q = m.q_neutral;
  const double dt = 1e-3;  // the bound holds up to integration error, small at 1 kHz
  s = fabric.step(s, dt);
  double H = fabric.diagnostics().energy + fabric.diagnostics().potential;
  const double H0 = H;
  double worst = 0;
  for (int k = 0; k < 5000; ++k) {
    s = fabric.step(s, dt);
    const double Hn = fabric.diagnostics().energy + fabric.diagnostics().potential;
    worst = std::max(worst, Hn - H);
    H = Hn;
  }
  CHECK(H < 0.1 * H0);
  CHECK(worst <= 1e-3 * H0);
}

TEST_CASE("a moving obstacle approaching the arm: it comes within range, the arm moves away, clearance stays positive",
          "[controller][moving]") {
  const RobotModel<7>& m = bundled_panda();
  const Eigen::Vector3d hand = ee_pose(m, m.q_neutral).translation();
  World w;
  const int id = w.add(Obstacle::sphere(0.06, hand + Eigen::Vector3d(0.5, 0.0, 0.0)));
  w.obstacle(id).v_WO = Eigen::Vector3d(-0.25, 0.0, 0.0);  // drives at the hand, stops at its start point
  FabricController<7> fabric(m);
  fabric.set_world(w);
  FabricState<7> s;
  s.q = m.q_neutral;
  double min_clearance = 1e9;
  int max_pairs = 0;
  for (int k = 0; k < 6 * 60; ++k) {
    if (k == 2 * 60) w.obstacle(id).v_WO.setZero();
    s = fabric.step(s, kDt);
    w.advance(kDt);
    min_clearance = std::min(min_clearance, fabric.diagnostics().components.min_clearance);
    max_pairs = std::max(max_pairs, fabric.diagnostics().components.obstacle_pairs);
  }
  const double moved = (ee_pose(m, s.q).translation() - hand).norm();
  const double final_gap = (ee_pose(m, s.q).translation() - w.obstacles()[0].X_WO.translation()).norm();
  std::printf("moving obstacle: min clearance %.3f m, up to %d approaching pairs, hand moved %.3f m, ends %.3f m from the "
              "obstacle's centre\n", min_clearance, max_pairs, moved, final_gap);
  CHECK(max_pairs > 0);                                   // the obstacle came within the barriers' activation range
  CHECK(min_clearance < 0.5 * fabric.params().obstacle.activation);  // and close
  CHECK(min_clearance > 0);                                // but never touched
  CHECK(moved > 0.06);                                     // the hand left the point the obstacle drove to
  CHECK(final_gap > 0.06);
}

TEST_CASE("bad input gives fabrics::Error, an unreachable goal settles without fault", "[controller][errors]") {
  const RobotModel<7>& m = bundled_panda();
  FabricController<7> fabric(m);
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.translation().x() = std::nan("");
  CHECK_THROWS_WITH(fabric.set_goal(bad), Catch::Contains("goal"));
  CHECK_THROWS_WITH(fabric.set_goal(Eigen::Isometry3d::Identity(), "no_such_frame"), Catch::Contains("no_such_frame"));
  CHECK_THROWS_AS(fabric.set_joint_target(Vec<7>::Constant(std::nan(""))), Error);
  FabricState<7> s;
  s.q = m.q_neutral;
  s.qd[2] = std::numeric_limits<double>::infinity();
  CHECK_THROWS_WITH(fabric.step(s, kDt), Catch::Contains("state"));
  s.qd.setZero();
  CHECK_THROWS_WITH(fabric.step(s, 0.0), Catch::Contains("dt"));
  World w;
  CHECK_THROWS_AS(w.add(Obstacle::sphere(0.1, Eigen::Vector3d(std::nan(""), 0, 0))), Error);
  FabricParams p;
  p.control.damping = -1;
  CHECK_THROWS_WITH(FabricController<7>(m, p), Catch::Contains("damping"));
  // unreachable: 3 m away
  Eigen::Isometry3d far = ee_pose(m, m.q_neutral);
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.5);
  fabric.set_goal(far);
  for (int k = 0; k < 20 * 60; ++k) s = fabric.step(s, kDt);
  CHECK(s.q.allFinite());
  CHECK(s.qd.norm() < 0.05);
  CHECK(ee_pose(m, s.q).translation().x() > 0.7);  // stretched toward it
}

TEST_CASE("a controller step does not allocate", "[controller][alloc]") {
  const RobotModel<7>& m = bundled_panda();
  World w = scene("shelf");
  FabricController<7> fabric(m);
  fabric.set_world(w);
  fabric.set_goal(down({0.62, 0.0, 0.4}));
  FabricState<7> s;
  s.q = m.q_neutral;
  for (int k = 0; k < 30; ++k) s = fabric.step(s, kDt);  // warm
  Eigen::internal::set_is_malloc_allowed(false);
  bool failed = false;
  try {
    for (int k = 0; k < 200; ++k) s = fabric.step(s, kDt);
  } catch (...) {
    failed = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(failed);
  CHECK(fabric.diagnostics().components.obstacle_pairs > 0);
}

TEST_CASE("the UR5e controller instantiates and reaches a nearby goal", "[controller][ur5e]") {
  const RobotModel<6> ur = robots::ur5e();
  FabricController<6> fabric(ur);
  Eigen::Isometry3d G = ee_pose(ur, ur.q_neutral);
  G.translation() += Eigen::Vector3d(0.05, 0.1, -0.05);
  fabric.set_goal(G);
  FabricState<6> s;
  s.q = ur.q_neutral;
  bool reached = false;
  for (int k = 0; k < 600 && !reached; ++k) {
    s = fabric.step(s, kDt);
    reached = at_goal(ee_pose(ur, s.q), G);
  }
  CHECK(reached);
}
