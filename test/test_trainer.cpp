// The example trainer's environment (examples/trainer): observation and action shapes, the BPS
// against brute force, exploration-map counts and intrinsic reward, reward values on hand-made
// cases, the curriculum's switch rules, equivalence with pure fabrics, the config's errors, and a
// short training run whose checkpoint loads and whose policy acts.
#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include <fabrics/io.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/scenes.hpp>

#include "../examples/trainer/config.hpp"

namespace {

using trainer::EnvConfig;
using trainer::FabricEnv;
using trainer::Grid;

std::shared_ptr<const fabrics::RobotModel<7>> panda() {
  static const auto m = std::make_shared<const fabrics::RobotModel<7>>(fabrics::robots::panda());
  return m;
}

// A problem in free space (optionally with one obstacle) from q_neutral to the pose of \p q_goal.
fabrics::Problem free_problem(const fabrics::Vec<7>& q_start, const fabrics::Vec<7>& q_goal, fabrics::World world = {}) {
  fabrics::Problem p;
  p.name = "hand-made";
  p.world = std::move(world);
  p.start.assign(q_start.data(), q_start.data() + 7);
  p.goal.frame = "panda_hand";
  p.goal.X_BG = fabrics::frame_pose(*panda(), q_goal, "panda_hand");
  p.goal.configuration.assign(q_goal.data(), q_goal.data() + 7);
  return p;
}

EnvConfig small_config() {
  EnvConfig c;
  c.keypoints = fabrics::KeypointBox::panda_hand();
  return c;
}

}  // namespace

TEST_CASE("trainer env: observation and action shapes follow Table 3.2 / 3.3", "[trainer]") {
  const int S = static_cast<int>(panda()->spheres.size());
  EnvConfig c = small_config();
  FabricEnv<7> env(panda(), c);
  CHECK(env.obs_dim() == 3 * 16 * 16 * 16 + 20 * 20 * 20 + 24 + 7 + 24 + 3 * 7 + S + 2);
  CHECK(env.act_dim() == 3 + 3 + 7 + 1);
  CHECK(env.ticks_per_action() == 30);
  CHECK(env.max_actions() == 40);
  c.joint_action = false;
  c.exploration_map = false;
  FabricEnv<7> lean(panda(), c);
  CHECK(lean.act_dim() == 7);
  CHECK(lean.obs_dim() == 3 * 16 * 16 * 16 + 24 + 7 + 24 + 3 * 7 + S + 2);
  // The network's view of the same layout.
  const ppo::ThesisInputs in = trainer::thesis_inputs(small_config(), env.obs_dim());
  CHECK(in.size() == env.obs_dim());
  CHECK(in.proprio == env.obs_dim() - 3 * 4096 - 8000);

  // Flat features: goal keypoints first, then q, ... (checked against the KeypointBox).
  const fabrics::Vec<7> q0 = panda()->q_neutral;
  fabrics::Vec<7> q1 = q0;
  q1[0] += 0.5;
  const fabrics::Problem p = free_problem(q0, q1);
  const Eigen::VectorXf o = env.reset_to(p);
  REQUIRE(o.size() == env.obs_dim());
  const auto goal_kp = c.keypoints.corners(p.goal.X_BG);
  const Eigen::Index off = env.bps_size() + env.explore_size();
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) CHECK(o[off + 3 * i + k] == Approx(goal_kp[i][k]).margin(1e-6));
  for (int j = 0; j < 7; ++j) CHECK(o[off + 24 + j] == Approx(q0[j]).margin(1e-6));
  CHECK(o[env.obs_dim() - 2] == 0.0f);  // switch off
  CHECK(o[env.obs_dim() - 1] == 0.0f);  // progress 0
  // Empty world: BPS vectors are zero, dynamic BPS distances at the cap.
  CHECK(o.head(env.bps_size()).cwiseAbs().maxCoeff() == 0.0f);
  for (int s = 0; s < S; ++s) CHECK(o[off + 24 + 7 + 24 + 21 + s] == Approx(c.bps_cap));
}

TEST_CASE("trainer env: the static BPS matches brute-force nearest surface points", "[trainer]") {
  fabrics::World w;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.5, -0.2, 0.4);
  w.add(fabrics::Obstacle::box(Eigen::Vector3d(0.2, 0.3, 0.1), X));
  w.add(fabrics::Obstacle::sphere(0.15, Eigen::Vector3d(0.1, 0.5, 0.6)));
  Grid g;
  g.resolution = 6;
  std::vector<float> out(3 * g.size());
  trainer::basis_point_set(w, g, 10.0, out.data());
  // Brute force: dense samples on both surfaces (box faces on a grid, the sphere by directions).
  std::vector<Eigen::Vector3d> surface;
  const int M = 60;
  for (int face = 0; face < 6; ++face)
    for (int u = 0; u <= M; ++u)
      for (int v = 0; v <= M; ++v) {
        Eigen::Vector3d l;
        const double a = -0.5 + double(u) / M, b = -0.5 + double(v) / M, s = (face % 2) ? 0.5 : -0.5;
        const int ax = face / 2;
        l[ax] = s, l[(ax + 1) % 3] = a, l[(ax + 2) % 3] = b;
        surface.push_back(X * l.cwiseProduct(Eigen::Vector3d(0.2, 0.3, 0.1)));
      }
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  for (int k = 0; k < 40000; ++k) {
    const Eigen::Vector3d d = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
    surface.push_back(Eigen::Vector3d(0.1, 0.5, 0.6) + 0.15 * d);
  }
  const int P = g.size();
  for (int i = 0; i < g.resolution; ++i)
    for (int j = 0; j < g.resolution; ++j)
      for (int k = 0; k < g.resolution; ++k) {
        const Eigen::Vector3d b = g.node(i, j, k);
        double best = 1e9;
        for (const auto& s : surface) best = std::min(best, (s - b).norm());
        const int n = g.index(i, j, k);
        const Eigen::Vector3d v(out[n], out[P + n], out[2 * P + n]);
        CHECK(v.norm() == Approx(best).margin(6e-3));        // nearest distance, to the sampling's resolution
        CHECK(std::abs(w.distance(b + v)) < 1e-6);           // b + v lies on a surface (float32 vectors)
      }
  // The cap scales long vectors to its length without turning them.
  std::vector<float> capped(3 * g.size());
  trainer::basis_point_set(w, g, 0.1, capped.data());
  for (int n = 0; n < P; ++n) {
    const Eigen::Vector3d v(out[n], out[P + n], out[2 * P + n]), c(capped[n], capped[P + n], capped[2 * P + n]);
    CHECK(c.norm() <= 0.1 + 1e-6);
    if (v.norm() > 0.1) CHECK((c - v * (0.1 / v.norm())).norm() < 1e-5);
  }
}

TEST_CASE("trainer env: exploration-map counts and the intrinsic reward (eq. 3.17-3.18)", "[trainer]") {
  Grid g;
  g.resolution = 20;
  trainer::ExplorationMap map(g, 10.0, 0.25);
  const Eigen::Vector3d goal(0.5, 0.0, 0.5);
  const int a = g.cell_of(Eigen::Vector3d(0.5, 0.0, 0.5)), b = g.cell_of(Eigen::Vector3d(0.0, 0.3, 0.2)),
            c = g.cell_of(Eigen::Vector3d(1.0, -0.5, 1.0));
  REQUIRE(a >= 0);
  REQUIRE(b >= 0);
  REQUIRE(c >= 0);
  CHECK(g.cell_of(Eigen::Vector3d(3, 0, 0)) == -1);
  auto w = [&](int cell) {
    const int R = g.resolution, i = cell / (R * R), j = (cell / R) % R, k = cell % R;
    return 1.0 / ((g.cell_center(i, j, k) - goal).norm() + 0.25);
  };
  // The cell of a point contains it.
  const Eigen::Vector3d p(0.0, 0.3, 0.2);
  const int R = g.resolution, bi = b / (R * R), bj = (b / R) % R, bk = b % R;
  CHECK(((g.cell_center(bi, bj, bk) - p).cwiseAbs().array() <= 0.5 * (g.hi - g.lo).array() / R + 1e-12).all());
  CHECK(map.visit({a, b}, goal) == Approx(w(a) + w(b)));
  CHECK(map.visit({a, c}, goal) == Approx(w(a) * std::exp(-10.0) + w(c)));
  CHECK(map.visit({a}, goal) == Approx(w(a) * std::exp(-20.0)));
  CHECK(map.count(a) == 3);
  CHECK(map.count(b) == 1);
  CHECK(map.count(c) == 1);
  CHECK(map.unique() == 3);
  std::vector<float> flags(g.size());
  map.write(flags.data());
  CHECK(std::count(flags.begin(), flags.end(), 1.0f) == 3);
  CHECK(flags[b] == 1.0f);
  map.reset();
  CHECK(map.unique() == 0);
  CHECK(map.count(a) == 0);
}

TEST_CASE("trainer env: rewards on hand-made cases and the curriculum's switch rules", "[trainer]") {
  const fabrics::Vec<7> q0 = panda()->q_neutral;
  const fabrics::Problem at_goal = free_problem(q0, q0);  // the hand starts at its goal: d = 0
  EnvConfig c = small_config();
  c.intrinsic_reward = false;
  FabricEnv<7> env(panda(), c);
  Eigen::VectorXf hold = Eigen::VectorXf::Zero(env.act_dim());
  for (int j = 0; j < 7; ++j) {  // joint target = the start (normalised into ±1)
    const double lo = panda()->q_min[j], hi = panda()->q_max[j];
    hold[6 + j] = static_cast<float>(2 * (q0[j] - lo) / (hi - lo) - 1);
  }
  Eigen::VectorXf on = hold;
  on[env.act_dim() - 1] = 1.0f;
  Eigen::VectorXf off = hold;
  off[env.act_dim() - 1] = -1.0f;

  SECTION("stage 1: no task reward, the switch is held off") {
    env.set_stage(1);
    env.reset_to(at_goal);
    const ppo::StepResult r = env.step(on);
    CHECK(r.reward == 0.0f);
    CHECK_FALSE(env.switch_on());
    CHECK_FALSE(r.terminated);
  }
  SECTION("stage 2: sparse reward 50 at the goal; the switch latches on") {
    env.set_stage(2);
    env.reset_to(at_goal);
    ppo::StepResult r = env.step(on);
    CHECK(r.reward == Approx(50.0f));
    CHECK(env.switch_on());
    r = env.step(off);  // once on, it stays on for the episode
    CHECK(env.switch_on());
    CHECK(r.observation[env.obs_dim() - 2] == 1.0f);
    CHECK(r.reward == Approx(50.0f));
    env.reset_to(at_goal);
    CHECK_FALSE(env.switch_on());
  }
  SECTION("stage 2, far from the goal: no sparse reward; dense reward is -d") {
    fabrics::Vec<7> q1 = q0;
    q1[0] += 1.2;
    const fabrics::Problem far = free_problem(q0, q1);
    env.set_stage(2);
    env.reset_to(far);
    CHECK(env.step(off).reward == 0.0f);
    EnvConfig cd = c;
    cd.dense_reward = true;
    FabricEnv<7> dense(panda(), cd);
    dense.set_stage(2);
    dense.reset_to(far);
    const ppo::StepResult r = dense.step(off);
    const double d = cd.keypoints.error(fabrics::frame_pose(*panda(), dense.fabric_state().q, "panda_hand"), far.goal.X_BG);
    CHECK(r.reward == Approx(-d).epsilon(1e-5));
    CHECK(d > 0.2);
  }
  SECTION("intrinsic reward: weight 0.3 times the map's reward of the cells entered") {
    EnvConfig ci = small_config();
    ci.intrinsic_reward = true;
    FabricEnv<7> e(panda(), ci);
    e.set_stage(1);
    fabrics::Vec<7> q1 = q0;
    q1[0] += 1.2;
    const fabrics::Problem far = free_problem(q0, q1);
    e.reset_to(far);
    Eigen::VectorXf move = Eigen::VectorXf::Zero(e.act_dim());
    move[1] = 1.0f;  // +0.15 m in y per policy step
    double total = 0;
    int steps = 0;
    for (; steps < 6; ++steps) total += e.step(move).reward;
    CHECK(e.unique_cells() > 1);  // the hand crossed cells, each rewarded once
    CHECK(total > 0);
    // Upper bound: every new cell's weight is at most 1/0.25 = 4.
    CHECK(total <= 0.3 * 4.0 * (e.unique_cells() - 1) + 0.01);  // + revisits at e^-10
  }
  SECTION("episode ends by time (truncated) after 40 policy steps") {
    env.set_stage(2);
    env.reset_to(at_goal);
    int n = 0;
    ppo::StepResult r;
    do {
      r = env.step(on);
      ++n;
    } while (!r.truncated && !r.terminated && n < 100);
    CHECK(r.truncated);
    CHECK_FALSE(r.terminated);
    CHECK(n == 40);
    CHECK_THROWS_AS(env.step(on), fabrics::Error);  // no step after the end without a reset
  }
}

TEST_CASE("trainer env: a collision terminates the episode, bad actions are refused", "[trainer]") {
  const fabrics::Vec<7> q0 = panda()->q_neutral;
  fabrics::KinematicsData<7> kin(*panda());
  fabrics::forward_kinematics(*panda(), kin, q0);
  const Eigen::Vector3d hand = fabrics::frame_pose(*panda(), kin, panda()->frame_index("panda_hand")).translation();
  fabrics::World w;
  w.add(fabrics::Obstacle::sphere(0.05, hand));  // inside the hand at the start
  EnvConfig c = small_config();
  FabricEnv<7> env(panda(), c);
  env.reset_to(free_problem(q0, q0, w));
  Eigen::VectorXf a = Eigen::VectorXf::Zero(env.act_dim());
  const ppo::StepResult r = env.step(a);
  CHECK(r.terminated);
  CHECK(env.result().collision_world);
  env.reset_to(free_problem(q0, q0));
  Eigen::VectorXf bad = a;
  bad[0] = NAN;
  CHECK_THROWS_AS(env.step(bad), fabrics::Error);
  CHECK_THROWS_AS(env.step(Eigen::VectorXf::Zero(3)), fabrics::Error);
}

TEST_CASE("trainer env: switch on from the first step is pure fabrics (evaluate_problem)", "[trainer]") {
  const fabrics::Problem p = fabrics::family_problem(*panda(), "shelves", "panda_hand", 5, 0, "shelves-0");
  REQUIRE(p.goal.configuration.size() == 7);  // the goal approach's configuration is part of pure fabrics' set-up
  EnvConfig c = small_config();
  SECTION("the thesis's switch: the joint attractor off; pure fabrics without it") {
    c.fabric.joint.geometry_gain = 0.0;
  }
  SECTION("switch_to_pure_fabrics: the default fabric, joint attractor and approach configuration included") {
    c.switch_to_pure_fabrics = true;
  }
  SECTION("takeover: pure fabrics drives from the start and the switch keeps it") {
    c.switch_to_pure_fabrics = c.takeover = true;
  }
  FabricEnv<7> env(panda(), c);
  env.set_stage(2);
  env.reset_to(p);
  Eigen::VectorXf a = Eigen::VectorXf::Zero(env.act_dim());
  a[env.act_dim() - 1] = 1.0f;
  for (;;) {
    const ppo::StepResult r = env.step(a);
    if (r.terminated || r.truncated || env.result().success_strict) break;
  }
  fabrics::EvalOptions opt;
  opt.dynamics = false;
  opt.keypoints = c.keypoints;
  const fabrics::ProblemResult ref = fabrics::evaluate_problem(*panda(), c.fabric, p, opt);
  const fabrics::ProblemResult& got = env.result();
  CHECK(got.success_keypoint == ref.success_keypoint);
  CHECK(got.success_strict == ref.success_strict);
  CHECK(got.collision_world == ref.collision_world);
  CHECK(got.final_keypoint_error == Approx(ref.final_keypoint_error).margin(1e-9));
  CHECK(got.path_length == Approx(ref.path_length).margin(1e-9));
}

TEST_CASE("trainer env: takeover hands the arm to the policy and back (the thesis's switch stays on)", "[trainer]") {
  const fabrics::Vec<7> q0 = panda()->q_neutral, q1 = q0 + fabrics::Vec<7>::Constant(0.3);
  const fabrics::Problem p = free_problem(q0, q1);  // free space: pure fabrics reaches it
  EnvConfig c = small_config();
  c.bps.resolution = 4, c.explore.resolution = 4;
  c.switch_to_pure_fabrics = c.takeover = true;
  FabricEnv<7> env(panda(), c);
  const Eigen::Index A = env.act_dim(), D = env.obs_dim();
  Eigen::VectorXf on = Eigen::VectorXf::Zero(A), hold = Eigen::VectorXf::Zero(A);
  on[A - 1] = 1.0f, hold[A - 1] = -1.0f;  // hold: the hand's target where it is, the joint target mid-range
  env.set_stage(1);  // stage 1 forces the switch off, takeover or not
  CHECK(env.reset_to(p)[D - 2] == 0.0f);
  CHECK_FALSE(env.switch_on());
  env.set_stage(2);
  CHECK(env.reset_to(p)[D - 2] == 1.0f);  // stage 2: pure fabrics drives first, and the observation says so
  CHECK(env.switch_on());
  CHECK(env.step(on).observation[D - 2] == 1.0f);
  const double moved = (env.fabric_state().q - q0).norm();
  CHECK(moved > 0.01);  // the fabric drove toward the goal
  for (int k = 0; k < 6; ++k) CHECK(env.step(hold).observation[D - 2] == 0.0f);  // the policy has the arm
  CHECK_FALSE(env.switch_on());
  CHECK_FALSE(env.result().success_keypoint);  // holding the hand, the arm did not reach the goal
  for (int k = 0; k < 30 && !env.result().success_strict; ++k) env.step(on);  // handed back: pure fabrics finishes
  CHECK(env.switch_on());
  CHECK(env.result().success_strict);
  // The thesis's switch (takeover off): once on it stays on, whatever the action.
  c.takeover = false;
  FabricEnv<7> once(panda(), c);
  once.set_stage(2);
  once.reset_to(p);
  CHECK_FALSE(once.switch_on());  // the policy drives first
  once.step(on);
  once.step(hold);
  CHECK(once.switch_on());
  c.switch_to_pure_fabrics = false, c.takeover = true;
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("takeover") && Catch::Contains("switch_to_pure_fabrics"));
}

TEST_CASE("trainer env: a stalled fabric hands the arm to the policy (stall_speed)", "[trainer]") {
  EnvConfig c = small_config();
  c.bps.resolution = 4, c.explore.resolution = 4;
  c.switch_to_pure_fabrics = c.takeover = true;
  c.switch_deadline = 0.75;
  EnvConfig plain = c;
  // Pressed into this wall the fabric jitters at 0.2–1.3 rad/s (measured), so the test's threshold
  // is higher than the deployed 0.1: what is checked is the rule, not its value.
  c.stall_speed = 0.6;
  // Drives \p p with the switch always +1 ("keep the fabric") and returns the policy steps at which
  // the policy had the arm, checking each step against the rule as documented.
  auto run = [&](const EnvConfig& cfg, const fabrics::Problem& p, fabrics::ProblemResult& result) {
    FabricEnv<7> env(panda(), cfg);
    env.set_stage(2);
    env.reset_to(p);
    const Eigen::Index A = env.act_dim(), D = env.obs_dim();
    Eigen::VectorXf on = Eigen::VectorXf::Zero(A);
    on[A - 1] = 1.0f;
    std::vector<int> taken;
    // The hand's keypoint error at the start of every policy step, from the arm's configuration
    // (ideal tracking: the fabric's), for stall_progress's window.
    fabrics::KinematicsData<7> kin(*panda());
    auto error_at = [&](const fabrics::Vec<7>& q) {
      fabrics::forward_kinematics(*panda(), kin, q);
      return cfg.keypoints.error(fabrics::frame_pose(*panda(), kin, panda()->frame_index(p.goal.frame)), p.goal.X_BG);
    };
    const int window = std::max(1, static_cast<int>(std::lround(cfg.stall_window * cfg.policy_rate)));
    std::vector<double> errors;
    for (int k = 0;; ++k) {
      errors.push_back(error_at(env.fabric_state().q));
      const bool near = env.result().final_keypoint_error < cfg.success_threshold;
      const bool slow = env.fabric_state().qd.norm() < cfg.stall_speed;
      const bool crawling = cfg.stall_progress >= 0 && k >= window && errors[k - window] - errors[k] < cfg.stall_progress;
      const bool stalled = cfg.stall_speed >= 0 && env.switch_on() && k > 0 && k < 30 && !near && (slow || crawling);
      const ppo::StepResult r = env.step(on);
      CHECK(r.observation[D - 2] == (stalled ? 0.0f : 1.0f));  // the observation's switch: who drove this step
      CHECK(env.switch_on() == !stalled);
      if (stalled) taken.push_back(k);
      if (r.terminated || r.truncated) break;
    }
    result = env.result();
    return taken;
  };
  fabrics::ProblemResult with, without;
  SECTION("a fabric that reaches the goal never stalls: the rule leaves it pure fabrics") {
    const fabrics::Problem p = free_problem(panda()->q_neutral, panda()->q_neutral + fabrics::Vec<7>::Constant(0.3));
    CHECK(run(c, p, with).empty());
    run(plain, p, without);
    CHECK(with.success_strict);
    CHECK(with.path_length == without.path_length);
    CHECK(with.final_keypoint_error == without.final_keypoint_error);
  }
  SECTION("a wall stalls it: the policy drives, the switch hands back, and the rule takes over again") {
    const fabrics::Problem p = fabrics::family_problem(*panda(), "wall", "panda_hand", 11, 0, "w0");
    const std::vector<int> taken = run(c, p, with);
    CHECK(run(plain, p, without).empty());
    CHECK_FALSE(without.success_keypoint);  // pure fabrics stays behind the wall
    INFO("takeovers at policy steps " << Catch::Detail::stringify(taken));
    CHECK(taken.size() >= 2);  // measured: it stalls again after each hand-back
    CHECK(with.path_length != without.path_length);  // the policy's steps moved the arm elsewhere
  }
  SECTION("stall_progress: a hand whose error stops falling is taken over though the arm still moves") {
    // The speed test alone never fires here (‖q̇‖ < 0 is false): what hands the arm over is the
    // hand's error, which the wall stops from falling by 2 cm over 2 s.
    c.stall_speed = 0.0, c.stall_progress = 0.02, c.stall_window = 2.0;
    const fabrics::Problem wall = fabrics::family_problem(*panda(), "wall", "panda_hand", 11, 0, "w0");
    const std::vector<int> taken = run(c, wall, with);
    INFO("takeovers at policy steps " << Catch::Detail::stringify(taken));
    CHECK_FALSE(taken.empty());
    CHECK(taken.front() >= 4);  // not before a whole window has passed
    run(plain, wall, without);
    CHECK(with.path_length != without.path_length);  // the policy's steps moved the arm elsewhere
    // Converging in free space the error falls fast: the rule leaves it pure fabrics to the bit.
    const fabrics::Problem p = free_problem(panda()->q_neutral, panda()->q_neutral + fabrics::Vec<7>::Constant(0.3));
    CHECK(run(c, p, with).empty());
    run(plain, p, without);
    CHECK(with.success_strict);
    CHECK(with.path_length == without.path_length);
  }
  c.takeover = false;
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("stall_speed") && Catch::Contains("takeover"));
  c.takeover = true, c.stall_speed = std::nan("");
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("stall_speed"));
  c.stall_speed = -1.0, c.stall_progress = 0.02;
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("stall_progress") && Catch::Contains("stall_speed"));
  c.stall_speed = 0.1, c.stall_window = 0.0;
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("stall_window"));
  c.stall_window = 2.0, c.stall_progress = std::nan("");
  CHECK_THROWS_WITH(FabricEnv<7>(panda(), c), Catch::Contains("stall_progress"));
}

TEST_CASE("trainer: reset_switch_output makes the switch a constant above the threshold, the policy is pure fabrics", "[trainer]") {
  const fabrics::Problem p = fabrics::family_problem(*panda(), "shelves", "panda_hand", 5, 0, "shelves-0");
  EnvConfig c = small_config();
  c.switch_to_pure_fabrics = true;  // pure fabrics with the default fabric after the switch
  c.switch_threshold = 0.5;
  FabricEnv<7> env(panda(), c);
  const Eigen::Index D = env.obs_dim(), A = env.act_dim();
  for (const trainer::NetworkKind kind : {trainer::NetworkKind::kMlp, trainer::NetworkKind::kCnn}) {
    ppo::ActorCritic<float> ac(trainer::make_actor(kind, {32}, c, D, A), trainer::make_critic(kind, {32}, c, D));
    ppo::Rng rng(3);
    ac.init(rng, -0.5);
    std::mt19937 gen(5);  // "trained" parameters: every one moved
    std::normal_distribution<float> noise(0.0f, 0.05f);
    for (Eigen::Index i = 0; i < ac.params().size(); ++i) ac.params()[i] += noise(gen);
    const Eigen::MatrixXf obs = Eigen::MatrixXf::Random(D, 6);
    ppo::ActorCritic<float>::Work w;
    ac.reserve(w, 6);
    ac.forward(w, obs);
    const Eigen::MatrixXf before = ac.mean(w, 6);
    const Eigen::VectorXf params_before = ac.params();
    trainer::reset_switch_output(ac, 1.25);
    ac.forward(w, obs);
    const Eigen::MatrixXf after = ac.mean(w, 6);
    CHECK((after.row(A - 1).array() == 1.25f).all());                            // the switch: the constant, whatever the observation
    CHECK(after.topRows(A - 1) == before.topRows(A - 1));                         // every other action as it was
    CHECK((ac.params() - params_before).cwiseAbs().maxCoeff() > 0.0f);
    CHECK((after.row(A - 1).array() != before.row(A - 1).array()).all());
    // Only the switch row of the output layer changed: the critic and the log σ are untouched.
    CHECK(ac.params().tail(ac.params().size() - ac.critic_offset()) == params_before.tail(ac.params().size() - ac.critic_offset()));
  }
  // The MLP with that switch, rolled out deterministically, is pure fabrics.
  ppo::ActorCritic<float> ac(trainer::make_actor(trainer::NetworkKind::kMlp, {32}, c, D, A),
                             trainer::make_critic(trainer::NetworkKind::kMlp, {32}, c, D));
  ppo::Rng rng(4);
  ac.init(rng, -0.5);
  trainer::reset_switch_output(ac, 1.0);
  ppo::ActorCritic<float>::Work w;
  ac.reserve(w, 1);
  env.set_stage(2);
  Eigen::VectorXf o = env.reset_to(p);
  for (;;) {
    ac.forward(w, o);
    const Eigen::VectorXf a = ac.mean(w, 1);
    const ppo::StepResult r = env.step(a);
    if (r.terminated || r.truncated) break;
    o = r.observation;
  }
  fabrics::EvalOptions opt;
  opt.dynamics = false;
  opt.keypoints = c.keypoints;
  const fabrics::ProblemResult ref = fabrics::evaluate_problem(*panda(), c.fabric, p, opt);
  CHECK(env.switch_on());
  CHECK(env.result().success_keypoint == ref.success_keypoint);
  CHECK(env.result().final_keypoint_error == Approx(ref.final_keypoint_error).margin(1e-9));
  CHECK(env.result().path_length == Approx(ref.path_length).margin(1e-9));
  // An actor without a per-action output layer is refused by name.
  ppo::ActorCritic<float> shared(ppo::mlp<float>(D, {8}, A + 1, ppo::Activation::kELU, 0.01));
  CHECK_THROWS_WITH(trainer::reset_switch_output(shared, 1.0), Catch::Contains("no output layer"));
}

TEST_CASE("trainer config: defaults, round trip and errors naming the field", "[trainer]") {
  const trainer::TrainerConfig d = trainer::config_from_json("{}", "test.json");
  CHECK(d.robot == "panda");
  CHECK(d.env.bps.resolution == 16);
  CHECK(d.env.explore.resolution == 20);
  CHECK(d.env.intrinsic_weight == 0.3);
  CHECK(d.env.success_reward == 50.0);
  auto fails = [](const std::string& text, const std::string& needle) {
    try {
      trainer::config_from_json(text, "cfg.json");
    } catch (const fabrics::Error& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
      CHECK(std::string(e.what()).find("cfg.json") != std::string::npos);
      return;
    }
    FAIL("accepted: " << text);
  };
  fails("{\"envz\": 3}", "unknown field 'envz'");
  fails("{\"env\": {\"bps\": {\"resolutoin\": 3}}}", "env.bps.resolutoin");
  fails("{\"envs\": \"many\"}", "'envs'");
  fails("{\"mix\": {\"jungle\": 1}}", "jungle");
  fails("{\"mix\": {\"dataset\": 1}}", "dataset");
  fails("{\"network\": \"rnn\"}", "network");
  fails("[1, 2", "not JSON");
  fails("{\"robot\": \"kuka\"}", "bundled robot (panda, ur5e)");  // the registry's names, not a hard-coded list
  CHECK(trainer::config_from_json("{\"robot\": \"ur5e\"}", "cfg.json").robot == "ur5e");
  CHECK(d.switch_bias == 0.0);
  CHECK(d.eval_problems.empty());
  CHECK(trainer::config_from_json("{\"switch_bias\": 1.5}", "cfg.json").switch_bias == 1.5);
  CHECK(trainer::config_from_json("{\"eval_problems\": \"a.json\"}", "cfg.json").eval_problems == std::vector<std::string>{"a.json"});
  CHECK(trainer::config_from_json("{\"eval_problems\": [\"a.json\", \"b.json\"]}", "cfg.json").eval_problems ==
        std::vector<std::string>{"a.json", "b.json"});
  fails("{\"switch_bias\": \"on\"}", "'switch_bias'");
  fails("{\"eval_problems\": 3}", "'eval_problems'");
  // The warm start's fields.
  const trainer::TrainerConfig dm = trainer::config_from_json(
      "{\"env\": {\"joint_action\": true, \"joint_posture_gain\": 50}, \"demonstrations\": {\"problems\": 40, \"planning_time\": 0.25, "
      "\"lookahead\": 0.5, \"file\": \"d.safetensors\", \"epochs\": 7, \"lr\": 0.002, \"log_std\": -2, \"validation_fraction\": 0.1, \"weight_decay\": 0.05, "
      "\"input_noise\": 0.1}}",
      "cfg.json");
  CHECK(dm.demos.problems == 40);
  CHECK(dm.demos.planning_time == 0.25);
  CHECK(dm.demos.lookahead == 0.5);
  CHECK(dm.demo_file == "d.safetensors");
  CHECK(dm.clone.epochs == 7);
  CHECK(dm.clone.lr == 0.002);
  CHECK(dm.clone.log_std == -2);
  CHECK(dm.clone.validation_fraction == 0.1);
  CHECK(dm.clone.weight_decay == 0.05);
  fails("{\"demonstrations\": {\"weight_decay\": -0.1}}", "weight_decay");
  CHECK(dm.clone.input_noise == 0.1);
  fails("{\"demonstrations\": {\"input_noise\": -1}}", "input_noise");
  CHECK(dm.env.joint_posture_gain == 50);
  CHECK(d.demos.problems == 0);  // no warm start by default
  fails("{\"demonstrations\": {\"problemz\": 3}}", "demonstrations.problemz");
  fails("{\"env\": {\"joint_action\": false}, \"demonstrations\": {\"problems\": 3}}", "joint_action");
  fails("{\"demonstrations\": {\"epochs\": 0}}", "epochs");
  fails("{\"demonstrations\": {\"planning_time\": -1}}", "planning_time");
  fails("{\"demonstrations\": {\"plans\": 0}}", "demonstrations.plans");
  CHECK(trainer::config_from_json("{\"demonstrations\": {\"plans\": 3}}", "cfg.json").demos.plans == 3);
  CHECK(trainer::config_from_json("{\"demonstrations\": {\"plan_to_pose\": true}}", "cfg.json").demos.plan_to_pose);
  fails("{\"demonstrations\": {\"plan_to_pose\": 2}}", "plan_to_pose");
  const auto tk = trainer::config_from_json(
      "{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true}, \"demonstrations\": {\"stuck_speed\": 0.2, \"stuck_time\": 4}}", "cfg.json");
  CHECK(tk.env.takeover);
  CHECK(tk.demos.stuck_speed == 0.2);
  CHECK(tk.demos.stuck_time == 4);
  fails("{\"env\": {\"takeover\": true}}", "switch_to_pure_fabrics");
  fails("{\"demonstrations\": {\"stuck_time\": 0}}", "demonstrations.stuck_time");
  fails("{\"demonstrations\": {\"stuck_speed\": -1}}", "demonstrations.stuck_speed");
  fails("{\"env\": {\"stall_speed\": 0.1}}", "env.stall_speed");  // needs takeover
  fails("{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true, \"stall_progress\": 0.02}}", "env.stall_progress");  // needs stall_speed
  fails("{\"demonstrations\": {\"problems\": 5, \"fallback_plans\": true}}", "demonstrations.fallback_plans");  // needs takeover
  fails("{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true, \"stall_speed\": 0.1, \"stall_window\": -1}}", "env.stall_window");
  CHECK(trainer::config_from_json("{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true, \"stall_speed\": 0.1}}", "cfg.json").env.stall_speed == 0.1);
  CHECK(d.env.stall_speed < 0);  // off by default
  fails("{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true}, \"demonstrations\": {\"problems\": 5, \"plan_direct\": true}}",
        "env.takeover");
  CHECK(trainer::config_from_json("{\"env\": {\"switch_to_pure_fabrics\": true, \"takeover\": true}, \"demonstrations\": {\"problems\": 5, \"dagger_rounds\": 1}}",
                                  "cfg.json").demos.dagger_rounds == 1);  // the takeover expert relabels too
  EnvConfig e;
  e.joint_posture_gain = 20;
  e.translation_scale = 0.2;
  e.bps.resolution = 7;
  e.exploration_map = false;
  e.switch_to_pure_fabrics = e.takeover = true;
  e.stall_speed = 0.15;
  e.stall_progress = 0.03, e.stall_window = 5.0;
  EnvConfig back;
  trainer::env_from_json(trainer::env_to_json(e), back);
  CHECK(trainer::env_to_json(back) == trainer::env_to_json(e));
}

TEST_CASE("trainer: the 3D-CNN on grids too coarse for its kernels is refused naming the config fields", "[trainer]") {
  // BPS head k4 s2, k3 s2, k2 s1: 12³ is the smallest grid it fits; exploration head k4 s2, k3 s2,
  // k3 s1: 16³. The sizes just below are refused, naming the field, for the actor and the critic.
  auto build = [](Eigen::Index bps, Eigen::Index map) {
    EnvConfig c;
    c.bps.resolution = bps;
    c.explore.resolution = map;
    const Eigen::Index D = 3 * bps * bps * bps + map * map * map + 40;
    return std::make_pair(trainer::make_actor(trainer::NetworkKind::kCnn, {}, c, D, 7), trainer::make_critic(trainer::NetworkKind::kCnn, {}, c, D));
  };
  CHECK_NOTHROW(build(12, 16));
  CHECK_THROWS_WITH(build(11, 16), Catch::Contains("env.bps.resolution 11") && Catch::Contains("network \"cnn\""));
  CHECK_THROWS_WITH(build(12, 15), Catch::Contains("env.explore.resolution 15"));
  EnvConfig no_map;
  no_map.bps.resolution = 8;
  no_map.exploration_map = false;
  CHECK_THROWS_WITH(trainer::make_critic(trainer::NetworkKind::kCnn, {}, no_map, 3 * 512 + 40),
                    Catch::Contains("env.bps.resolution 8") && !Catch::Contains("env.explore"));
}

TEST_CASE("trainer: a short training run checkpoints, resumes and exports a policy that acts", "[trainer][smoke]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "fabrics_trainer_smoke";
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto model = panda();
  EnvConfig c = small_config();
  c.bps.resolution = 4;
  c.explore.resolution = 5;
  c.episode_time = 4.0;
  std::vector<fabrics::Problem> problems;
  for (int i = 0; i < 3; ++i) problems.push_back(fabrics::family_problem(*model, "wall", "panda_hand", 11, i, "w" + std::to_string(i)));
  auto pool = std::make_shared<const std::vector<fabrics::Problem>>(problems);
  auto make = [&](std::uint64_t seed) {
    std::vector<FabricEnv<7>> envs;
    for (int e = 0; e < 2; ++e) envs.emplace_back(model, c, pool);
    const Eigen::Index D = envs[0].obs_dim(), A = envs[0].act_dim();
    ppo::PPOConfig pc;
    pc.horizon = 8, pc.epochs = 2, pc.minibatch_size = 16, pc.threads = 2, pc.seed = seed;
    ppo::ActorCritic<float> ac(trainer::make_actor(trainer::NetworkKind::kMlp, {32}, c, D, A),
                               trainer::make_critic(trainer::NetworkKind::kMlp, {32}, c, D));
    return std::make_unique<ppo::PPO<FabricEnv<7>>>(std::move(envs), std::move(ac), pc);
  };
  auto algo_ptr = make(4);
  auto& algo = *algo_ptr;
  for (auto& e : algo.envs()) e.set_stage(2);
  for (int u = 0; u < 2; ++u) algo.update(4);
  trainer::EpisodeStats st;
  for (auto& e : algo.envs()) st.merge(e.take_stats());
  CHECK(st.episodes >= 2);  // 8-step episodes, 16 steps per env
  const std::string ckpt = (dir / "ckpt.safetensors").string(), pol = (dir / "policy.safetensors").string();
  algo.save_checkpoint(ckpt);
  algo.export_policy(pol);
  trainer::save_policy_info(pol + ".json", {"panda", trainer::NetworkKind::kMlp, {32}, c, {}});
  // The checkpoint loads into a fresh trainer with the same parameters.
  auto again_ptr = make(99);
  auto& again = *again_ptr;
  again.load_checkpoint(ckpt);
  CHECK(again.model().params() == algo.model().params());
  CHECK(again.env_steps() == algo.env_steps());
  again.update(4);  // and trains on
  // The exported policy acts through fabrics-eval's path.
  const trainer::PolicyInfo info = trainer::load_policy_info(pol + ".json");
  // The keypoint box (observed and measured) is the robot's, as in training: the file does not hold it.
  CHECK(info.env.keypoints.half_extents == fabrics::KeypointBox::for_robot("panda").half_extents);
  CHECK(info.env.keypoints.center == fabrics::KeypointBox::for_robot("panda").center);
  const auto res = trainer::evaluate_policy<7>(model, info, pol, problems, 2, 2);
  REQUIRE(res.size() == 2);
  for (const auto& r : res) {
    CHECK(r.duration > 0);
    CHECK(r.reaction_time > 0);
    CHECK(std::isfinite(r.final_keypoint_error));
  }
  // ...identically on one thread.
  const auto res1 = trainer::evaluate_policy<7>(model, info, pol, problems, 2, 1);
  for (int i = 0; i < 2; ++i) CHECK(res1[i].final_keypoint_error == res[i].final_keypoint_error);
  // An ensemble description ("ensemble": other exports, relative to its folder): the policy
  // averaged with itself acts as the policy alone; with the trained-on copy, as neither.
  fs::create_directories(dir / "members");
  const std::string pol2 = (dir / "members" / "policy2.safetensors").string(), ens = (dir / "ensemble.safetensors").string();
  again.export_policy(pol2);
  fs::copy_file(pol, ens);
  trainer::PolicyInfo self = info;
  self.ensemble = {pol};
  trainer::save_policy_info(ens + ".json", self);
  const auto res_self = trainer::evaluate_policy<7>(model, trainer::load_policy_info(ens + ".json"), ens, problems, 2, 2);
  for (int i = 0; i < 2; ++i) CHECK(res_self[i].final_keypoint_error == Approx(res[i].final_keypoint_error).margin(1e-6));
  trainer::PolicyInfo pair = info;
  pair.ensemble = {pol2};
  trainer::save_policy_info(ens + ".json", pair);
  CHECK(nlohmann::json::parse(fabrics::read_file(ens + ".json"))["ensemble"] == nlohmann::json::array({"members/policy2.safetensors"}));
  const trainer::PolicyInfo pair_back = trainer::load_policy_info(ens + ".json");
  REQUIRE(pair_back.ensemble.size() == 1);
  CHECK(fs::equivalent(pair_back.ensemble[0], pol2));
  const auto actor_of = [&] { return trainer::load_policy(pair_back, ens, algo.envs()[0].obs_dim(), algo.envs()[0].act_dim()); };
  CHECK(actor_of()->members() == 2);
  {
    std::ofstream(ens + ".json") << "{\"format\": \"fabrics-trainer-policy\", \"robot\": \"panda\", \"network\": \"mlp\", \"mlp_hidden\": [32], \"env\": {}, \"ensembel\": []}";
    CHECK_THROWS_WITH(trainer::load_policy_info(ens + ".json"), Catch::Contains("ensemble.safetensors.json") && Catch::Contains("ensembel"));
    std::ofstream(ens + ".json") << "{\"format\": \"fabrics-trainer-policy\", \"robot\": \"panda\", \"network\": \"mlp\", \"mlp_hidden\": [32], \"env\": {}, \"ensemble\": [\"gone.safetensors\"]}";
    const trainer::PolicyInfo gone = trainer::load_policy_info(ens + ".json");
    CHECK_THROWS_WITH(trainer::load_policy(gone, ens, algo.envs()[0].obs_dim(), algo.envs()[0].act_dim()), Catch::Contains("gone.safetensors"));
  }
  fs::remove_all(dir);
}

TEST_CASE("trainer env: the UR5e (6 joints) has its own shapes and steps", "[trainer]") {
  auto ur = std::make_shared<const fabrics::RobotModel<6>>(fabrics::robots::ur5e());
  EnvConfig c;
  c.bps.resolution = 4;
  c.explore.resolution = 5;
  trainer::FabricEnv<6> env(ur, c);
  const int S = static_cast<int>(ur->spheres.size());
  CHECK(env.act_dim() == 6 + 6 + 1);
  CHECK(env.obs_dim() == 3 * 64 + 125 + 24 + 6 + 24 + 18 + S + 2);
  const std::string tip = ur->frames[ur->tip_frame].name;
  const fabrics::Problem p = fabrics::family_problem(*ur, "forest", tip, 2, 0, "ur-0");
  Eigen::VectorXf o = env.reset_to(p);
  CHECK(o.allFinite());
  env.set_stage(2);
  const ppo::StepResult r = env.step(Eigen::VectorXf::Zero(env.act_dim()));
  CHECK(r.observation.size() == env.obs_dim());
  CHECK(r.observation.allFinite());
}

#ifdef FABRICS_HAVE_OMPL
TEST_CASE("trainer: planner demonstrations reach goals pure fabrics misses, and their file round-trips", "[trainer][demonstrations]") {
  // The wall family: a wall between the hand and the goal, pure fabrics' local minimum (README
  // "Demonstration: escaping the local minimum of a wall").
  std::vector<fabrics::Problem> problems;
  for (int i = 0; i < 6; ++i) problems.push_back(fabrics::family_problem(*panda(), "wall", "panda_hand", 11, i, "w" + std::to_string(i)));
  problems.push_back(free_problem(panda()->q_neutral, panda()->q_neutral + fabrics::Vec<7>::Constant(0.2)));  // free space: direct
  EnvConfig c = small_config();
  c.bps.resolution = 4, c.explore.resolution = 4;
  c.joint_action = true, c.joint_posture_gain = 50, c.translation_scale = 0.3, c.rotation_scale = 0.5, c.switch_deadline = 0.75;
  c.switch_to_pure_fabrics = true, c.switch_threshold = 0.5;
  c.episode_time = 12.0;  // the walls' expert needs about 8 s; shorter keeps the sanitized run short
  trainer::DemoConfig dc;
  dc.problems = static_cast<int>(problems.size());
  dc.planning_time = 0.5;
  const trainer::Demonstrations d = trainer::demonstrate<7>(panda(), c, problems, dc, 2);
  INFO("direct " << d.direct << ", planned " << d.planned << ", plans not found " << d.plan_failures << ", kept " << d.kept);
  CHECK(d.problems == 7);
  CHECK(d.direct >= 1);               // the free-space problem at least
  CHECK(d.planned >= 3);              // most walls defeat pure fabrics
  CHECK(d.kept >= d.planned - d.plan_failures - 1);  // the expert reaches what it planned (measured: all)
  const Eigen::Index A = 6 + 7 + 1;
  REQUIRE(d.actions.rows() == A);
  REQUIRE(d.obs.cols() == d.actions.cols());
  CHECK(d.obs.cols() > d.direct + d.kept);  // a planned rollout gives several policy steps
  CHECK(d.actions.cwiseAbs().maxCoeff() <= 1.0f);
  // A direct problem's sample asks for the switch alone; a planned one's first sample weighs every action.
  int switch_only = 0, full = 0;
  for (Eigen::Index k = 0; k < d.weights.cols(); ++k) {
    if (d.weights.col(k).head(A - 1).sum() == 0) {
      ++switch_only;
      CHECK(d.actions(A - 1, k) == 1.0f);
    } else if (d.weights(A - 1, k) > 0) {
      ++full;
      CHECK(d.actions(A - 1, k) == -1.0f);
    }
  }
  CHECK(switch_only >= d.direct);
  CHECK(full >= d.kept);
  // The file round-trips bit for bit; a missing one is named.
  const std::string path = "trainer_test_demos.safetensors";
  trainer::save_demonstrations(path, d);
  const trainer::Demonstrations back = trainer::load_demonstrations(path);
  CHECK(back.obs == d.obs);
  CHECK(back.actions == d.actions);
  CHECK(back.weights == d.weights);
  CHECK(back.kept == d.kept);
  std::remove(path.c_str());
  REQUIRE_THROWS_WITH(trainer::load_demonstrations("no_such_demos.safetensors"), Catch::Contains("no_such_demos"));
  c.joint_action = false;
  REQUIRE_THROWS_WITH(trainer::demonstrate<7>(panda(), c, problems, dc, 1), Catch::Contains("joint_action"));
}

TEST_CASE("trainer: the takeover expert lets pure fabrics drive, then plans from where it stalls", "[trainer][demonstrations]") {
  std::vector<fabrics::Problem> problems;
  for (int i = 0; i < 4; ++i) problems.push_back(fabrics::family_problem(*panda(), "wall", "panda_hand", 11, i, "w" + std::to_string(i)));
  problems.push_back(free_problem(panda()->q_neutral, panda()->q_neutral + fabrics::Vec<7>::Constant(0.2)));  // free space: direct
  EnvConfig c = small_config();
  c.bps.resolution = 4, c.explore.resolution = 4;
  c.joint_action = true, c.joint_posture_gain = 50, c.translation_scale = 0.3, c.rotation_scale = 0.5;
  c.switch_to_pure_fabrics = c.takeover = true;
  c.episode_time = 14.0;
  c.stall_speed = 0.6;  // a stall rule these walls trigger (see the stall_speed test): the expert's roll-outs leave it off (checked below)
  c.stall_progress = 0.02, c.stall_window = 2.0;  // and its crawl test, off in the expert's roll-outs too
  trainer::DemoConfig dc;
  dc.problems = static_cast<int>(problems.size());
  dc.planning_time = 0.5;
  dc.stuck_time = 3.0;  // the walls hold pure fabrics well before that
  const trainer::Demonstrations d = trainer::demonstrate<7>(panda(), c, problems, dc, 2);
  const Eigen::Index A = d.actions.rows();
  // The labels of a takeover expert's demonstrations \p d, as documented.
  auto check_labels = [&](const trainer::Demonstrations& d) {
  INFO("direct " << d.direct << ", planned " << d.planned << ", plans not found " << d.plan_failures << ", kept " << d.kept);
  CHECK(d.direct >= 1);  // the free-space problem at least
  CHECK(d.planned >= 2);
  CHECK(d.kept >= 1);    // measured: every planned wall
  CHECK(d.settings.find("takeover=1") != std::string::npos);
  int waits = 0, stalled = 0, takeovers = 0;
  for (Eigen::Index k = 0; k < d.weights.cols(); ++k) {
    const bool full = d.weights.col(k).head(A - 1).sum() > 0;
    if (!full) {  // the switch alone: "keep the fabric" (or hand back), or "take over" in a state pure fabrics stalled in
      CHECK(std::abs(d.actions(A - 1, k)) == 1.0f);
      if (d.actions(A - 1, k) < 0) CHECK(d.obs(d.obs.rows() - 2, k) == 1.0f);  // "take over": pure fabrics drove into it (no stall rule in the expert's roll-out)
      ++(d.actions(A - 1, k) > 0 ? waits : stalled);
      continue;
    }
    CHECK(d.actions(A - 1, k) == -1.0f);  // the expert drives
    if (k > 0 && d.weights.col(k - 1).head(A - 1).sum() > 0) continue;
    ++takeovers;  // the first step of a takeover: pure fabrics drove the step before
    REQUIRE(k > 0);
    CHECK(d.actions(A - 1, k - 1) == 1.0f);
  }
  CHECK(takeovers == d.kept);  // one takeover per kept planned rollout, each after the fabric drove
  CHECK(waits >= d.direct + 2 * d.kept);  // a direct problem's states, and a kept one's wait and hand-back
  CHECK(stalled >= d.kept);  // pure fabrics' states from the stall on (the wall holds it to the episode's end)
  };
  check_labels(d);
  {  // fallback_plans: the expert's labels and records keep their invariants (the walls may all be kept on
     // their first plan, so the fallback itself is not forced here), and its settings differ
    trainer::DemoConfig fc = dc;
    fc.plans = 3, fc.fallback_plans = true;
    const trainer::Demonstrations f = trainer::demonstrate<7>(panda(), c, problems, fc, 2);
    CHECK(f.settings.find(";fallback_plans=1") != std::string::npos);
    CHECK(trainer::demo_settings(fc, c) != trainer::demo_settings(dc, c));  // a cached file of the other kind is refused
    check_labels(f);
    CHECK(f.kept + f.plan_failures <= f.planned);
    for (std::size_t i = 0; i < f.kinds.size(); ++i) CHECK((f.kinds[i] == 2) == !f.paths[i].empty());  // each kept problem stores the plan it followed
    EnvConfig plain = c;
    plain.takeover = false, plain.stall_speed = plain.stall_progress = -1.0;
    CHECK_THROWS_WITH(trainer::demonstrate<7>(panda(), plain, problems, fc, 2), Catch::Contains("fallback_plans"));
  }

  // DAgger for this expert (relabel): a policy that keeps the fabric never leaves its route, whose
  // states are labelled already, so there is nothing to relabel; one that takes over at once is
  // told, on the free-space problem, to hand back, and on a planned one, the plan's carrot.
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "fabrics_takeover_relabel";
  std::filesystem::create_directories(dir);
  auto export_constant_switch = [&](double bias) {
    std::vector<FabricEnv<7>> envs;
    envs.emplace_back(panda(), c, std::make_shared<const std::vector<fabrics::Problem>>(problems));
    const Eigen::Index D = envs[0].obs_dim();
    ppo::PPOConfig pc;
    pc.horizon = 4, pc.minibatch_size = 4, pc.threads = 1;
    ppo::PPO<FabricEnv<7>> algo(std::move(envs), ppo::ActorCritic<float>(trainer::make_actor(trainer::NetworkKind::kMlp, {16}, c, D, A),
                                                                        trainer::make_critic(trainer::NetworkKind::kMlp, {16}, c, D)), pc);
    trainer::reset_switch_output(algo.model(), bias);
    const std::string path = (dir / ("switch" + std::to_string(bias) + ".safetensors")).string();
    algo.export_policy(path);
    return path;
  };
  auto actor = [&](Eigen::Index D, Eigen::Index act) { return trainer::make_actor(trainer::NetworkKind::kMlp, {16}, c, D, act); };
  dc.dagger_rounds = 1;
  // The roll-outs run as deployed: with the stall rule on, a policy that keeps the fabric is handed
  // the arm where the walls stall it, and those states are relabelled.
  CHECK(trainer::relabel<7>(panda(), c, problems, d, dc, export_constant_switch(1.5), actor, 2).obs.cols() > 0);
  c.stall_speed = c.stall_progress = -1.0;
  const trainer::Demonstrations kept_on = trainer::relabel<7>(panda(), c, problems, d, dc, export_constant_switch(1.5), actor, 2);
  CHECK(kept_on.obs.cols() == 0);
  const trainer::Demonstrations taken = trainer::relabel<7>(panda(), c, problems, d, dc, export_constant_switch(-1.5), actor, 2);
  int hand_back = 0, carrot = 0;
  for (Eigen::Index k = 0; k < taken.weights.cols(); ++k) {
    if (taken.weights.col(k).head(A - 1).sum() == 0) {
      CHECK(taken.actions(A - 1, k) == 1.0f);
      ++hand_back;
    } else {
      CHECK(taken.actions(A - 1, k) == -1.0f);
      CHECK(taken.actions.col(k).cwiseAbs().maxCoeff() <= 1.0f);
      ++carrot;
    }
  }
  INFO("relabelled: " << hand_back << " hand back, " << carrot << " carrot");
  CHECK(hand_back >= 5);              // the free-space problem's states after the first step, at least
  CHECK(carrot >= 5);  // the planned problems' states while their plan lasts (d.kept >= 1 above)
  std::filesystem::remove_all(dir);

  // plan_to_pose: the plans end at an IK solution of the goal pose, not necessarily at its configuration.
  dc.plan_to_pose = true;
  const trainer::Demonstrations dp = trainer::demonstrate<7>(panda(), c, problems, dc, 2);
  CHECK(dp.settings == trainer::demo_settings(dc, c));
  CHECK(dp.settings.find(";plan_to_pose=2") != std::string::npos);
  CHECK(dp.kept >= 1);
  fabrics::KinematicsData<7> kin(*panda());
  for (std::size_t i = 0; i < dp.kinds.size(); ++i) {
    if (dp.kinds[i] != 2) continue;
    const std::vector<double>& flat = dp.paths[i];
    REQUIRE(flat.size() >= 14);
    const fabrics::Vec<7> last = Eigen::Map<const fabrics::Vec<7>>(flat.data() + flat.size() - 7);
    fabrics::forward_kinematics(*panda(), kin, last);
    const Eigen::Isometry3d X = fabrics::frame_pose(*panda(), kin, panda()->frame_index(problems[i].goal.frame));
    CHECK((X.translation() - problems[i].goal.X_BG.translation()).norm() < 2e-3);
    CHECK(Eigen::AngleAxisd(X.linear().transpose() * problems[i].goal.X_BG.linear()).angle() < 1e-2);
  }
}

TEST_CASE("trainer: demonstrations extended by later problems equal those made at once", "[trainer][demonstrations]") {
  std::vector<fabrics::Problem> problems;  // free space: pure fabrics reaches every goal, so no plan's timing enters
  for (int i = 0; i < 3; ++i) problems.push_back(free_problem(panda()->q_neutral, panda()->q_neutral + fabrics::Vec<7>::Constant(0.1 + 0.05 * i)));
  EnvConfig c = small_config();
  c.bps.resolution = 4, c.explore.resolution = 4;
  c.joint_action = true, c.joint_posture_gain = 50;
  c.switch_to_pure_fabrics = c.takeover = true;
  trainer::DemoConfig dc;
  dc.problems = 3;
  const trainer::Demonstrations whole = trainer::demonstrate<7>(panda(), c, problems, dc, 2);
  dc.problems = 1;
  trainer::Demonstrations part = trainer::demonstrate<7>(panda(), c, {problems[0]}, dc, 1);
  dc.problems = 2;
  part.extend(trainer::demonstrate<7>(panda(), c, {problems[1], problems[2]}, dc, 2));
  CHECK(whole.direct == 3);
  CHECK(part.problems == 3);
  CHECK(part.direct == whole.direct);
  CHECK(part.kinds == whole.kinds);
  CHECK(part.paths.size() == 3);
  REQUIRE(part.obs.cols() == whole.obs.cols());
  CHECK(whole.obs.cols() > 3);  // a "keep" sample per policy step of each roll-out
  CHECK(part.obs == whole.obs);
  CHECK(part.actions == whole.actions);
  CHECK(part.weights == whole.weights);
}
#endif
