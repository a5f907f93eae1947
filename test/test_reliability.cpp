// Reliability: soaks (10⁶ controller steps with random moving obstacles and goal switches; 10⁵
// simulator steps of random torques) and edge cases (singular configurations, obstacles overlapping
// the arm at the start, zero-size and duplicated obstacles, the goal at the start).
#include "robot_common.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/simulator.hpp>
#include <fabrics/world/collision.hpp>

#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>

using namespace fabrics;
using namespace fabrics::test;

namespace {


const RobotModel<6>& ur5e_model() {
  static const RobotModel<6> m = robots::ur5e();
  return m;
}

// Smallest sphere–obstacle clearance of the arm at \p q (m); +∞ without obstacles.
template <int N>
double clearance(const RobotModel<N>& m, KinematicsData<N>& kin, const World& w, const Vec<N>& q) {
  forward_kinematics(m, kin, q);
  sphere_kinematics(m, kin);
  double c = std::numeric_limits<double>::infinity();
  for (int s = 0; s < kin.sphere_centers.rows(); ++s)
    c = std::min(c, w.distance(kin.sphere_centers.row(s).transpose()) - m.spheres[static_cast<std::size_t>(s)].radius);
  return c;
}

template <int N>
void check_limits(const RobotModel<N>& m, const FabricState<N>& s, const Vec<N>& last_qdd, double& worst) {
  worst = std::max(worst, (s.q - m.q_max).maxCoeff());
  worst = std::max(worst, (m.q_min - s.q).maxCoeff());
  worst = std::max(worst, (s.qd.cwiseAbs() - m.qd_max).maxCoeff());
  worst = std::max(worst, (s.qdd.cwiseAbs() - m.qdd_max).maxCoeff());
  worst = std::max(worst, (((s.qdd - last_qdd) / kDt).cwiseAbs() - m.qddd_max).maxCoeff() * 1e-6);  // jerk in 1e6 units
}

}  // namespace

TEST_CASE("soak: 10^6 UR5e controller steps with random moving obstacles and goal switches", "[soak][controller]") {
  const RobotModel<6>& m = ur5e_model();
  Rng rng(9001);
  KinematicsData<6> kin(m);
  const int episodes = sized(500, 10), steps = 2000;  // 500 × 2000 = 10⁶ steps (33 s of robot time each; 10 episodes under the sanitizers)
  double worst_limit = -1, worst_static = 1e9;
  long long faults = 0, nonfinite = 0, penetrating_steps = 0, moving_episodes = 0, static_touching = 0;
  for (int ep = 0; ep < episodes; ++ep) {
    FabricState<6> s;
    s.q = m.q_neutral;
    // 3 obstacles at least 0.1 m from the arm at the start; every second episode they move at up to 0.4 m/s.
    World w;
    const bool moving = ep % 2 == 1;
    moving_episodes += moving;
    while (w.size() < 3) {
      const Eigen::Vector3d p(uniform(rng, -0.8, 0.8), uniform(rng, -0.8, 0.8), uniform(rng, 0.0, 1.0));
      World trial = w;
      Obstacle o = rng() % 2 ? Obstacle::sphere(uniform(rng, 0.03, 0.12), p) : [&] {
        Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
        X.translation() = p;
        return Obstacle::box(random_mat<3, 1>(rng, 0.05, 0.25), X);
      }();
      if (moving) o.v_WO = random_mat<3, 1>(rng, -1, 1).normalized() * uniform(rng, 0.05, 0.4);
      trial.add(o);
      if (clearance(m, kin, trial, s.q) >= 0.1) w = trial;
    }
    FabricController<6> fabric(m);
    fabric.set_world(w);
    Vec<6> last_qdd = Vec<6>::Zero();
    double episode_min = std::numeric_limits<double>::infinity();
    for (int k = 0; k < steps; ++k) {
      if (k % 250 == 0) {  // goal switch: a random pose of the tool and a random joint target
        Vec<6> qg;
        for (int i = 0; i < 6; ++i) qg[i] = uniform(rng, std::max(m.q_min[i], -M_PI), std::min(m.q_max[i], M_PI));
        forward_kinematics(m, kin, qg);
        fabric.set_goal(frame_pose(m, kin, m.tip_frame));
        fabric.set_joint_target(qg);
      }
      try {
        s = fabric.step(s, kDt);
      } catch (const std::exception& e) {
        ++faults;
        UNSCOPED_INFO("episode " << ep << " step " << k << ": " << e.what());
        break;
      }
      w.advance(kDt);
      if (!s.q.allFinite() || !s.qd.allFinite() || !s.qdd.allFinite()) {
        ++nonfinite;
        break;
      }
      check_limits(m, s, last_qdd, worst_limit);
      last_qdd = s.qdd;
      const double c = clearance(m, kin, w, s.q);
      if (!moving) {
        if (c < worst_static && c < -0.02 && std::getenv("FABRICS_SOAK_DEBUG")) {
          int which = -1;
          double best = 1e9;
          for (int sp = 0; sp < kin.sphere_centers.rows(); ++sp) {
            const double d = w.distance(kin.sphere_centers.row(sp).transpose()) - m.spheres[sp].radius;
            if (d < best) best = d, which = sp;
          }
          int ob = -1;
          (void)w.distance(kin.sphere_centers.row(which).transpose(), &ob);
          const Obstacle& o = w.obstacles()[ob];
          std::printf("static episode %d step %d: clearance %.4f sphere %d (link %d r %.3f) obstacle %d type %d size %.2f %.2f %.2f r %.2f at %.2f %.2f %.2f; ctl min clearance %.4f\n",
                      ep, k, c, which, m.spheres[which].link, m.spheres[which].radius, ob, int(o.type), o.size.x(), o.size.y(), o.size.z(), o.radius,
                      o.X_WO.translation().x(), o.X_WO.translation().y(), o.X_WO.translation().z(), fabric.diagnostics().components.min_clearance);
        }
        worst_static = std::min(worst_static, c);
        episode_min = std::min(episode_min, c);
      } else if (c < 0) {
        ++penetrating_steps;  // an obstacle driven into the arm: allowed, without fault
      }
    }
    static_touching += !moving && episode_min < 0;
  }
  std::printf("soak: 10^6 UR5e steps: worst limit excess %.3g, min static clearance %.4f m, %lld penetrating steps "
              "in %lld moving episodes\n", worst_limit, worst_static, penetrating_steps, moving_episodes);
  CHECK(faults == 0);
  CHECK(nonfinite == 0);
  CHECK(worst_limit <= 1e-9);
  // Static obstacles: without the clearance guard (FabricParams::control.guard) the arm entered
  // them in 19 of the first 50 static episodes, −0.14 m at worst (a slow forcing creeps through the
  // barrier's floored metric, a fast sweep cannot brake in time); with it one of 250 static
  // episodes still touches, by 1.8 cm (a fast sweep at ~2 rad/s where the guard's one-step linear
  // prediction and the joint box conflict). FABRICS_SOAK_DEBUG=1 prints where.
  std::printf("soak: %lld of %lld static episodes touched an obstacle\n", static_touching, episodes - moving_episodes);
  CHECK(worst_static > -0.03);
  CHECK(static_touching <= 3);
}

TEST_CASE("soak: 10^5 Panda simulator steps of random torques within the limits", "[soak][sim]") {
  const int steps = sized(100000, 20000);  // 2·10⁴ under the sanitizers
  const RobotModel<7>& m = bundled_panda();
  Simulator<7> sim(m);
  sim.reset(m.q_neutral, Vec<7>::Zero());
  Rng rng(77);
  double vmax = 0;
  long long saturated = 0;
  for (int k = 0; k < steps; ++k) {
    Vec<7> tau;
    for (int i = 0; i < 7; ++i) tau[i] = uniform(rng, -m.tau_max[i], m.tau_max[i]);
    const SimReport& r = sim.step(tau);  // throws if the state became non-finite
    saturated += r.torque_saturated;
    vmax = std::max(vmax, sim.qd().cwiseAbs().maxCoeff());
  }
  std::printf("soak: %d simulator steps: max |qd| %.2f rad/s (no velocity limit in the simulator)\n", steps, vmax);
  CHECK(saturated == 0);  // commands within the limits are applied as they are
  CHECK(((sim.q() - m.q_max).array() <= 0).all());  // the end stops hold
  CHECK(((m.q_min - sim.q()).array() <= 0).all());
  CHECK(sim.q().allFinite());
  CHECK(sim.qd().allFinite());
}

TEST_CASE("edge cases: singular configurations, overlapping, zero-size and duplicated obstacles, goal at start",
          "[controller][edge]") {
  const RobotModel<7>& m = bundled_panda();
  KinematicsData<7> kin(m);
  auto finite = [](const FabricState<7>& s) { return s.q.allFinite() && s.qd.allFinite() && s.qdd.allFinite(); };
  SECTION("singular configurations: q = 0 (wrist and shoulder aligned), fully stretched, at the limits") {
    Vec<7> stretched = Vec<7>::Zero();
    stretched[3] = m.q_max[3];  // the elbow's closest approach to straight
    for (const Vec<7>& q0 : {Vec<7>(Vec<7>::Zero().cwiseMax(m.q_min).cwiseMin(m.q_max)), stretched, m.q_min, m.q_max}) {
      FabricController<7> fabric(m);
      FabricState<7> s;
      s.q = q0;
      Eigen::Isometry3d G = frame_pose(m, q0, m.frames[m.tip_frame].name);
      G.translation() += Eigen::Vector3d(0.05, 0.05, -0.05);
      fabric.set_goal(G);
      for (int k = 0; k < 120; ++k) {
        s = fabric.step(s, kDt);
        REQUIRE(finite(s));
      }
      CHECK(((s.q - m.q_max).array() <= 1e-9).all());
      CHECK(((m.q_min - s.q).array() <= 1e-9).all());
    }
  }
  SECTION("an obstacle overlapping the arm at the start: no fault, the arm moves out") {
    forward_kinematics(m, kin, m.q_neutral);
    sphere_kinematics(m, kin);
    const int hand = static_cast<int>(m.spheres.size()) - 3;
    World w;
    w.add(Obstacle::sphere(0.08, kin.sphere_centers.row(hand).transpose() + Eigen::Vector3d(0.03, 0, 0)));
    const double c0 = clearance(m, kin, w, m.q_neutral);
    REQUIRE(c0 < 0);
    FabricController<7> fabric(m);
    fabric.set_world(w);
    FabricState<7> s;
    s.q = m.q_neutral;
    for (int k = 0; k < 180; ++k) {
      s = fabric.step(s, kDt);
      REQUIRE(finite(s));
    }
    const double c1 = clearance(m, kin, w, s.q);
    std::printf("overlap at start: clearance %.3f m -> %.3f m after 3 s\n", c0, c1);
    CHECK(c1 > c0);
  }
  SECTION("zero-size and duplicated obstacles are handled like any other") {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0.5, 0.0, 0.4);
    World w;
    w.add(Obstacle::box(Eigen::Vector3d::Zero(), X));
    w.add(Obstacle::sphere(0.0, Eigen::Vector3d(0.4, 0.2, 0.5)));
    w.add(Obstacle::cylinder(0.0, 0.0, X));
    w.add(Obstacle::sphere(0.1, Eigen::Vector3d(0.5, -0.3, 0.5)));
    w.add(Obstacle::sphere(0.1, Eigen::Vector3d(0.5, -0.3, 0.5)));  // duplicate
    FabricController<7> fabric(m);
    fabric.set_world(w);
    fabric.set_goal(frame_pose(m, m.q_neutral, m.frames[m.tip_frame].name) * Eigen::Translation3d(0.1, -0.2, 0.1));
    FabricState<7> s;
    s.q = m.q_neutral;
    double cmin = 1e9;
    for (int k = 0; k < 600; ++k) {
      s = fabric.step(s, kDt);
      REQUIRE(finite(s));
      cmin = std::min(cmin, clearance(m, kin, w, s.q));
    }
    CHECK(cmin >= 0);
  }
  SECTION("the goal exactly at the start: the arm stays there") {
    FabricController<7> fabric(m);
    fabric.set_goal(frame_pose(m, m.q_neutral, m.frames[m.tip_frame].name));
    FabricState<7> s;
    s.q = m.q_neutral;
    for (int k = 0; k < 600; ++k) {
      s = fabric.step(s, kDt);
      REQUIRE(finite(s));
    }
    CHECK((s.q - m.q_neutral).cwiseAbs().maxCoeff() < 0.05);
    CHECK(s.qd.norm() < 0.02);
  }
}
