// The energy-checked step (ControlParams::energy_check; README "Guarantees": Stability): the raw
// fabric — no (Mₑ + αI) limiter, no state box, no clearance guard — at the rates it runs at.
#include "common.hpp"
#include "controller_common.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/world/clearance.hpp>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <cstdio>

using namespace fabrics;
using namespace fabrics::test;

namespace {

/// The raw fabric the stability theorem is about, with or without the energy check.
FabricParams raw_params(bool check) {
  FabricParams p;
  p.control.limit_acceleration = false;
  p.control.enforce_state_limits = false;
  p.control.guard.enabled = false;
  p.control.energy_check = check;
  return p;
}

/// What one reach of the raw fabric did.
struct RawRun {
  bool diverged = false;     ///< the fabric became non-finite (step threw) or the arm ran away
  bool converged = false;    ///< the hand ended within 1 cm / 15° of the goal
  int rises = 0;             ///< steps where Hₑ + ψ rose beyond the tolerance
  int rises_unexplained = 0; ///< of those, with no obstacle barrier active at either tick
  double worst_rise = 0;     ///< largest relative rise (E′ − E) / (1 + |E|)
  int stops = 0;             ///< ticks that ended in the check's last resort
  int max_substeps = 1;      ///< most sub-steps of one tick
};

/// Reaches \p G from the neutral pose for \p seconds at step \p dt; \p moving, where given, is
/// advanced by dt after every step (its obstacles move with their twists).
RawRun reach(const FabricParams& p, const Eigen::Isometry3d& G, World* world, double dt, double seconds, bool moving) {
  const RobotModel<7>& m = bundled_panda();
  FabricController<7> fabric(m, p);
  if (world) fabric.set_world(*world);
  FabricState<7> s;
  s.q = m.q_neutral;
  fabric.set_goal_with_posture(G, s.q);
  RawRun r;
  double E_prev = 0;
  int pairs_prev = 0;
  const int steps = static_cast<int>(std::lround(seconds / dt));
  for (int k = 0; k < steps; ++k) {
    try {
      s = fabric.step(s, dt);
    } catch (const Error&) {
      r.diverged = true;
      return r;
    }
    if (!(s.qd.norm() < 1e3)) {  // a finite but runaway arm is divergence too
      r.diverged = true;
      return r;
    }
    const FabricDiagnostics& d = fabric.diagnostics();  // of the state this step was given
    const double E = d.energy + d.potential;
    const int pairs = d.components.obstacle_pairs;
    if (k > 0) {
      const double rise = (E - E_prev) / (1 + std::abs(E_prev));
      r.worst_rise = std::max(r.worst_rise, rise);
      if (rise > p.control.energy_tolerance) {
        ++r.rises;
        if (pairs == 0 && pairs_prev == 0) ++r.rises_unexplained;
      }
    }
    r.stops += d.energy_stopped;
    r.max_substeps = std::max(r.max_substeps, d.energy_substeps);
    E_prev = E;
    pairs_prev = pairs;
    if (moving) world->advance(dt);
  }
  r.converged = at_goal(ee_pose(m, s.q), G);
  return r;
}

/// A random goal (a collision-free configuration's hand pose) at least \p clearance from \p world.
Eigen::Isometry3d random_goal(Rng& rng, const CollisionChecker<7>& cc, KinematicsData<7>& kin, const World* world,
                              double clearance) {
  const RobotModel<7>& m = bundled_panda();
  for (;;) {
    random_free_configuration(rng, cc, kin);  // leaves kin at the configuration
    if (!world || sphere_clearance(m, kin, *world) >= clearance) return frame_pose(m, kin, m.tip_frame);
  }
}

/// Three random boxes in front of the arm, at least 5 cm from its spheres at the neutral pose.
World random_boxes(Rng& rng, KinematicsData<7>& kin) {
  const RobotModel<7>& m = bundled_panda();
  for (;;) {
    World w;
    for (int b = 0; b < 3; ++b) {
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = Eigen::Vector3d(uniform(rng, 0.3, 0.8), uniform(rng, -0.6, 0.6), uniform(rng, 0.05, 0.9));
      X.linear() = Eigen::AngleAxisd(uniform(rng, -M_PI, M_PI), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      w.add(Obstacle::box(Eigen::Vector3d(uniform(rng, 0.05, 0.25), uniform(rng, 0.05, 0.25), uniform(rng, 0.05, 0.25)), X));
    }
    forward_kinematics(m, kin, m.q_neutral);
    sphere_kinematics(m, kin);
    if (sphere_clearance(m, kin, w) >= 0.05) return w;
  }
}

}  // namespace

TEST_CASE("energy check: without it the raw fabric diverges at 60 Hz (the premise)", "[controller][theorem][energy]") {
  const RobotModel<7>& m = bundled_panda();
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  Rng rng(2001);
  const int n = sized(20, 6);
  int diverged = 0;
  for (int g = 0; g < n; ++g) diverged += reach(raw_params(false), random_goal(rng, cc, kin, nullptr, 0), nullptr, kDt, 10.0, false).diverged;
  std::printf("raw fabric, no energy check, 60 Hz: %d of %d reaches diverged\n", diverged, n);
  CHECK(diverged >= n / 4);  // measured 18 of 20 (README "Guarantees": Stability)
}

TEST_CASE("energy check: the raw fabric never gains energy at 60 and 30 Hz, free and among boxes, and converges",
          "[controller][theorem][energy]") {
  const RobotModel<7>& m = bundled_panda();
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  for (const double rate : {60.0, 30.0}) {
    for (const bool boxes : {false, true}) {
      Rng rng(boxes ? 2003 : 2002);
      const int n = sized(200, 8);  // 200 reaches per rate and scene (8 under the sanitizers)
      int diverged = 0, converged = 0, rises = 0, stops = 0, max_substeps = 1;
      double worst = 0;
      for (int g = 0; g < n; ++g) {
        World w = boxes ? random_boxes(rng, kin) : World{};
        const Eigen::Isometry3d G = random_goal(rng, cc, kin, boxes ? &w : nullptr, 0.03);
        const RawRun r = reach(raw_params(true), G, boxes ? &w : nullptr, 1.0 / rate, 10.0, false);
        diverged += r.diverged;
        converged += r.converged;
        rises += r.rises;
        stops += r.stops;
        max_substeps = std::max(max_substeps, r.max_substeps);
        worst = std::max(worst, r.worst_rise);
      }
      std::printf("raw fabric + energy check, %.0f Hz, %s: %d diverged, %d / %d converged to 1 cm / 15 deg, %d rises (worst "
                  "%.2e), %d stops, up to %d sub-steps a tick\n",
                  rate, boxes ? "3 random boxes" : "free space", diverged, converged, n, rises, worst, stops, max_substeps);
      CHECK(diverged == 0);
      CHECK(rises == 0);  // Hₑ + ψ non-increasing at every step, within the tolerance
      // measured 190–191 of 200 in each of the four (IK posture on); looser under the sanitizers' 8
      CHECK(converged >= (kSanitized ? (boxes ? 0.6 : 0.75) : 0.9) * n);
    }
  }
}

TEST_CASE("energy check: with moving obstacles energy enters only through an active barrier, and nothing diverges",
          "[controller][theorem][energy][moving]") {
  const RobotModel<7>& m = bundled_panda();
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  Rng rng(2004);
  const int n = sized(200, 4);  // 200 reaches (4 under the sanitizers: the obstacles make many sub-steps)
  int diverged = 0, rises = 0, unexplained = 0;
  for (int g = 0; g < n; ++g) {
    World w;
    const Eigen::Vector3d hand = ee_pose(m, m.q_neutral).translation();
    for (int o = 0; o < 2; ++o) {  // spheres that start 0.5–0.8 m away and drive through the arm's workspace
      const Eigen::Vector3d dir = Eigen::Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -0.3, 0.3)).normalized();
      const int id = w.add(Obstacle::sphere(uniform(rng, 0.04, 0.1), hand + uniform(rng, 0.5, 0.8) * dir));
      w.obstacle(id).v_WO = -uniform(rng, 0.05, 0.3) * dir;
    }
    const Eigen::Isometry3d G = random_goal(rng, cc, kin, nullptr, 0);
    const RawRun r = reach(raw_params(true), G, &w, kDt, 10.0, true);
    diverged += r.diverged;
    rises += r.rises;
    unexplained += r.rises_unexplained;
  }
  std::printf("raw fabric + energy check, 60 Hz, 2 moving spheres: %d of %d diverged, %d rises of H_e + psi, %d of them "
              "with no obstacle barrier active\n", diverged, n, rises, unexplained);
  CHECK(diverged == 0);
  CHECK(rises > 0);  // the obstacles did put energy in (the test saw what it is about)
  CHECK(unexplained == 0);
}

TEST_CASE("energy check: the checked step does not allocate, and refuses bad parameters", "[controller][energy][alloc]") {
  const RobotModel<7>& m = bundled_panda();
  FabricParams p = raw_params(true);
  FabricController<7> fabric(m, p);
  World w;
  w.add(Obstacle::sphere(0.08, ee_pose(m, m.q_neutral).translation() + Eigen::Vector3d(0.15, 0, 0)));
  fabric.set_world(w);
  FabricState<7> s;
  s.q = m.q_neutral;
  s.qd.setConstant(1.5);  // fast toward the limits and the sphere: the check splits and scales
  int split = 0;
  bool failed = false;
  Eigen::internal::set_is_malloc_allowed(false);
  try {
    for (int k = 0; k < 120; ++k) {
      s = fabric.step(s, 1.0 / 30);
      split += fabric.diagnostics().energy_substeps > 1 || fabric.diagnostics().energy_projected;
    }
  } catch (...) {
    failed = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(failed);
  CHECK(split > 0);  // the corrections ran under the guard
  FabricParams bad;
  bad.control.energy_tolerance = -1;
  CHECK_THROWS_WITH(FabricController<7>(m, bad), Catch::Contains("energy_tolerance"));
  bad = FabricParams{};
  bad.control.max_energy_halvings = 50;
  CHECK_THROWS_WITH(FabricController<7>(m, bad), Catch::Contains("max_energy_halvings"));
}

TEST_CASE("energy check: reusing the check's evaluation (first same as last) changes no step, and is dropped whenever an input changed",
          "[controller][energy][reuse]") {
  // Two controllers, one reusing the check's evaluation and one evaluating every step afresh, fed
  // the same states, goals and worlds: every returned state and diagnostic must agree bit for bit,
  // the reuse must happen on most ticks of a static scene, and never on a tick after the goal, a
  // component or an obstacle changed.
  const RobotModel<7>& m = bundled_panda();
  Rng rng(3107);
  KinematicsData<7> kin(m);
  for (const bool raw : {false, true}) {
    FabricParams on = raw ? raw_params(true) : FabricParams{};
    FabricParams off = on;
    off.control.reuse_evaluation = false;
    World w = random_boxes(rng, kin);
    FabricController<7> a(m, on), b(m, off);
    a.set_world(w);
    b.set_world(w);
    FabricState<7> sa, sb;
    sa.q = sb.q = m.q_neutral;
    const Eigen::Isometry3d G0 = ee_pose(m, m.q_neutral) * Eigen::Translation3d(0.15, -0.2, 0.1);
    const Eigen::Isometry3d G1 = ee_pose(m, m.q_neutral) * Eigen::Translation3d(-0.1, 0.25, 0.05);
    a.set_goal(G0);
    b.set_goal(G0);
    int reused = 0, stale = 0, differ = 0;
    const int ticks = 600;
    for (int k = 0; k < ticks; ++k) {
      bool changed = false;
      if (k == 200) {  // a new goal through the controller
        a.set_goal(G1);
        b.set_goal(G1);
        changed = true;
      }
      if (k == 300) {  // a component changed through its reference
        a.joint().set_target(m.q_neutral);
        b.joint().set_target(m.q_neutral);
        changed = true;
      }
      if (k >= 400 && k % 50 == 0) {  // an obstacle moved by hand, behind the controller's back
        w.obstacle(0).X_WO.translation().y() += 0.01;
        changed = true;
      }
      if (k >= 450 && k < 470) {  // a moving obstacle: the world changes every tick
        w.obstacle(1).v_WO = Eigen::Vector3d(0, 0, -0.1);
        w.advance(kDt);
        changed = true;
      } else {
        w.obstacle(1).v_WO.setZero();
      }
      sa = a.step(sa, kDt);
      sb = b.step(sb, kDt);
      const FabricDiagnostics &da = a.diagnostics(), &db = b.diagnostics();
      reused += da.reused_evaluation;
      stale += changed && da.reused_evaluation;
      differ += std::memcmp(sa.q.data(), sb.q.data(), sizeof(double) * 7) != 0 ||
                std::memcmp(sa.qd.data(), sb.qd.data(), sizeof(double) * 7) != 0 ||
                std::memcmp(sa.qdd.data(), sb.qdd.data(), sizeof(double) * 7) != 0 || da.energy != db.energy ||
                da.potential != db.potential || da.components.obstacle_pairs != db.components.obstacle_pairs ||
                da.components.min_clearance != db.components.min_clearance;
      CHECK_FALSE(db.reused_evaluation);
    }
    std::printf("reuse of the check's evaluation (%s): %d of %d steps reused, %d differing steps\n", raw ? "raw fabric" : "default",
                reused, ticks, differ);
    CHECK(differ == 0);
    CHECK(stale == 0);
    CHECK(reused > ticks / 4);  // the scene is static on most ticks, and the check accepts most steps
  }
}
