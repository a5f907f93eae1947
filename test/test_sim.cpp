// The simulator: passive energy conservation, agreement with direct ABA integration, bounded
// tracking of fabric trajectories, torque limits, moving obstacles, the collision monitor, no
// allocation in a step, clear errors.
#include "robot_common.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/problem_set.hpp>
#include <fabrics/sim/evaluation.hpp>
#include <fabrics/sim/scenes.hpp>
#include <fabrics/sim/simulator.hpp>

#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {
SimParams<7> passive_params(double rate) {
  SimParams<7> p;
  p.rate = rate;
  p.gravity = false;
  p.joint_damping = p.joint_friction = p.torque_limits = p.collisions = false;
  return p;
}
// Largest relative deviation of ½q̇ᵀMq̇ over 1 s of free motion without gravity.
double energy_drift(double rate) {
  Simulator<7> sim(bundled_panda(), passive_params(rate));
  Vec<7> q = bundled_panda().q_neutral, qd;
  qd << 0.6, -0.4, 0.5, 0.3, -0.7, 0.4, 0.8;
  sim.reset(q, qd);
  const double e0 = sim.kinetic_energy();
  double worst = 0;
  const int steps = static_cast<int>(rate);
  for (int i = 0; i < steps; ++i) {
    (void)sim.step(Vec<7>::Zero());
    worst = std::max(worst, std::abs(sim.kinetic_energy() - e0) / e0);
  }
  return worst;
}
}  // namespace

TEST_CASE("simulator: passive energy is conserved without gravity (first-order in dt)", "[sim][theorem]") {
  const double d1k = energy_drift(1000.0), d10k = energy_drift(10000.0);
  WARN("relative kinetic-energy drift over 1 s: " << d1k << " at 1 kHz, " << d10k << " at 10 kHz");
  REQUIRE(d1k < 1e-2);
  REQUIRE(d10k < d1k / 5.0);  // converges with the step: the dynamics conserve energy exactly
}

TEST_CASE("simulator: a free-falling unactuated arm matches direct ABA integration", "[sim]") {
  const RobotModel<7>& m = bundled_panda();
  SimParams<7> p;
  p.joint_stops = false;  // the integrator alone (the arm falls through its limits)
  p.joint_damping = p.joint_friction = p.collisions = false;
  Simulator<7> sim(m, p);
  Vec<7> q = m.q_neutral, qd = Vec<7>::Zero();
  sim.reset(q, qd);
  DynamicsData<7> d(m);
  const double h = sim.dt();
  for (int i = 0; i < 300; ++i) {
    (void)sim.step(Vec<7>::Zero());
    const Vec<7> qdd = aba(m, d, q, qd, Vec<7>::Zero());
    qd += h * qdd;
    q += h * qd;
  }
  REQUIRE((sim.q() - q).norm() < 1e-12);
  REQUIRE((sim.qd() - qd).norm() < 1e-12);
  REQUIRE((sim.q() - m.q_neutral).norm() > 0.05);  // it really fell
  // Against an accurate RK4 solution (h = 0.1 ms): semi-implicit Euler is first order, so the error
  // shrinks with the simulator's step.
  Vec<7> x = m.q_neutral, v = Vec<7>::Zero();
  const double hr = 1e-4;
  auto acc = [&](const Vec<7>& qq, const Vec<7>& vv) { return Vec<7>(aba(m, d, qq, vv, Vec<7>::Zero())); };
  for (int i = 0; i < 3000; ++i) {
    const Vec<7> k1v = acc(x, v), k1x = v;
    const Vec<7> k2v = acc(x + 0.5 * hr * k1x, v + 0.5 * hr * k1v), k2x = v + 0.5 * hr * k1v;
    const Vec<7> k3v = acc(x + 0.5 * hr * k2x, v + 0.5 * hr * k2v), k3x = v + 0.5 * hr * k2v;
    const Vec<7> k4v = acc(x + hr * k3x, v + hr * k3v), k4x = v + hr * k3v;
    x += hr / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += hr / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
  const double e1k = (sim.q() - x).cwiseAbs().maxCoeff();
  p.rate = 10000.0;
  Simulator<7> fine(m, p);
  fine.reset(m.q_neutral, Vec<7>::Zero());
  for (int i = 0; i < 3000; ++i) (void)fine.step(Vec<7>::Zero());
  const double e10k = (fine.q() - x).cwiseAbs().maxCoeff();
  WARN("free fall for 0.3 s, largest joint error against RK4: " << e1k << " rad at 1 kHz, " << e10k << " at 10 kHz");
  REQUIRE(e1k < 2e-2);
  REQUIRE(e10k < e1k / 5.0);
}

TEST_CASE("simulator: computed-torque tracking of a fabric trajectory stays within 10 mrad", "[sim][tracking]") {
  const RobotModel<7>& m = bundled_panda();
  FabricController<7> fabric(m);
  Eigen::Isometry3d goal = ee_pose(m, Vec<7>(m.q_neutral));
  goal.translation() += Eigen::Vector3d(0.1, 0.25, -0.2);
  fabric.set_goal(goal);
  Simulator<7> sim(m);
  FabricState<7> s;
  s.q = m.q_neutral;
  sim.reset(s.q, s.qd);
  const double dt = 1.0 / 60.0;
  const int sub = static_cast<int>(std::lround(dt * sim.params().rate));  // ≈ 17 physics steps per tick
  double worst = 0;
  for (int tick = 0; tick < 300; ++tick) {
    const FabricState<7> next = fabric.step(s, dt);
    for (int k = 1; k <= sub; ++k) {
      const double a = static_cast<double>(k) / sub;
      FabricState<7> d;  // linear interpolation between fabric ticks
      d.q = (1 - a) * s.q + a * next.q;
      d.qd = (1 - a) * s.qd + a * next.qd;
      d.qdd = (next.qd - s.qd) / dt;
      const SimReport& r = sim.track(d);
      REQUIRE_FALSE(r.contacts.any());
      REQUIRE((sim.tau().cwiseAbs().array() <= m.tau_max.array() + 1e-12).all());
      worst = std::max(worst, (sim.q() - d.q).cwiseAbs().maxCoeff());
    }
    s = next;
  }
  WARN("largest joint tracking error over 5 s: " << worst << " rad");
  REQUIRE(worst < 1e-2);  // 4.4 mrad measured: the interpolated reference jumps in q̈ at every tick
  REQUIRE((ee_pose(m, sim.q()).translation() - goal.translation()).norm() < 0.02);
}

TEST_CASE("simulator: torque limits, moving obstacles, the collision monitor, errors", "[sim]") {
  const RobotModel<7>& m = bundled_panda();
  Simulator<7> sim(m);
  const SimReport& r = sim.step(Vec<7>::Constant(1e4));
  REQUIRE(r.torque_saturated);
  REQUIRE(sim.tau() == m.tau_max);
  // A box around the hand is reported as a world contact; it moves with its velocity.
  sim.reset(m.q_neutral, Vec<7>::Zero());
  World world;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = ee_pose(m, Vec<7>(m.q_neutral)).translation();
  Obstacle box = Obstacle::box(Eigen::Vector3d(0.1, 0.1, 0.1), X);
  box.v_WO = Eigen::Vector3d(0.5, 0, 0);
  world.add(box);
  sim.set_world(&world);
  const SimReport& hit = sim.track({m.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()});
  REQUIRE(hit.contacts.world_contacts > 0);
  for (int i = 0; i < 999; ++i) (void)sim.track({m.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()});
  REQUIRE(world.obstacles()[0].X_WO.translation().x() == Approx(X.translation().x() + 0.5).epsilon(1e-9));
  REQUIRE_FALSE(sim.track({m.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()}).contacts.any());  // it has left
  Vec<7> bad = Vec<7>::Zero();
  bad[3] = std::nan("");
  REQUIRE_THROWS_AS(sim.step(bad), Error);
  REQUIRE_THROWS_AS(sim.track({bad, Vec<7>::Zero(), Vec<7>::Zero()}), Error);
  SimParams<7> p;
  p.rate = 0;
  REQUIRE_THROWS_AS(Simulator<7>(m, p), Error);
}

TEST_CASE("simulator: a tracked physics step does not allocate", "[sim][malloc]") {
  const RobotModel<7>& m = bundled_panda();
  SimParams<7> p;
  p.collisions = false;  // FCL allocates with its own allocator; the physics must not
  Simulator<7> sim(m, p);
  FabricState<7> d{m.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()};
  Eigen::internal::set_is_malloc_allowed(false);
  bool ok = true;
  try {
    for (int i = 0; i < 10; ++i) ok &= !sim.track(d).torque_saturated;
  } catch (...) {
    Eigen::internal::set_is_malloc_allowed(true);
    throw;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  REQUIRE(ok);
}

TEST_CASE("problem sets: JSON round trip, validation against the model, clear errors", "[sim][problems]") {
  const RobotModel<7>& m = bundled_panda();
  ProblemSet set;
  set.robot = "panda";
  Problem p;
  p.name = "shelf-0001";
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.5, -0.1, 0.4);
  p.world.add(Obstacle::box(Eigen::Vector3d(0.4, 0.6, 0.02), X));
  p.world.add(Obstacle::cylinder(0.05, 0.3, X));
  Obstacle s = Obstacle::sphere(0.1, Eigen::Vector3d(0.2, 0.3, 0.9));
  s.v_WO = Eigen::Vector3d(0.1, 0, -0.2);
  p.world.add(s);
  p.world.add(Obstacle::capsule(0.04, 0.2, X));
  p.start.assign(m.q_neutral.data(), m.q_neutral.data() + 7);
  p.goal.frame = "panda_hand";
  p.goal.X_BG = X;
  set.problems.push_back(p);
  const std::string path = "problems_test.json";
  save_problem_set(set, path);
  const ProblemSet back = load_problem_set(path);
  REQUIRE(back.robot == "panda");
  REQUIRE(back.problems.size() == 1);
  const Problem& q = back.problems[0];
  REQUIRE(q.name == p.name);
  REQUIRE(q.world.size() == 4);
  for (int k = 0; k < 4; ++k) {
    const Obstacle &a = p.world.obstacles()[k], &b = q.world.obstacles()[k];
    REQUIRE(a.type == b.type);
    REQUIRE((a.X_WO.matrix() - b.X_WO.matrix()).norm() < 1e-12);
    REQUIRE((a.size - b.size).norm() == 0.0);
    REQUIRE(a.radius == b.radius);
    REQUIRE(a.length == b.length);
    REQUIRE((a.v_WO - b.v_WO).norm() == 0.0);
  }
  REQUIRE(q.start == p.start);
  REQUIRE((q.goal.X_BG.matrix() - X.matrix()).norm() < 1e-12);
  back.validate(m);

  auto refused = [&](const std::string& text, const std::string& expect) {
    INFO(text);
    REQUIRE_THROWS_WITH(parse_problem_set(text, "bad.json"), Catch::Contains("bad.json") && Catch::Contains(expect));
  };
  const std::string goal = R"("goal": {"frame": "panda_hand", "position": [0.5, 0, 0.4], "quaternion_wxyz": [1, 0, 0, 0]})";
  refused("{", "malformed JSON");
  refused(R"({"problems": []})", "'robot'");
  refused(R"({"robot": "panda", "problems": [{"name": "a", "start": [0, 0], )" + goal + "}, {\"name\": \"a\", \"start\": [0], " + goal + "}]}", "duplicate");
  refused(R"({"robot": "panda", "problems": [{"name": "p7", "start": [0, "x"], )" + goal + "}]}", "problem 0 ('p7'): field 'start'[1]");
  refused(R"({"robot": "panda", "problems": [{"name": "p", "start": [0], "obstacles": [{"type": "box", "size": [1, 1], "position": [0, 0, 0]}], )" + goal + "}]}", "obstacles[0]: field 'size'");
  refused(R"({"robot": "panda", "problems": [{"name": "p", "start": [0], "obstacles": [{"type": "cone", "position": [0, 0, 0]}], )" + goal + "}]}", "unknown obstacle type 'cone'");
  refused(R"({"robot": "panda", "problems": [{"name": "p", "start": [0], "obstacles": [{"type": "sphere", "radius": -1, "position": [0, 0, 0]}], )" + goal + "}]}", "'radius' must be a positive");
  refused(R"({"robot": "panda", "problems": [{"name": "p", "start": [0], "goal": {"frame": "panda_hand", "position": [0, 0, 0], "quaternion_wxyz": [2, 0, 0, 0]}}]})", "unit quaternion");
  refused(R"({"robot": "panda", "problems": [{"name": "p", "start": [0]}]})", "missing field 'goal'");
  // Model validation names the problem and the field.
  ProblemSet wrong = back;
  wrong.problems[0].start.pop_back();
  REQUIRE_THROWS_WITH(wrong.validate(m), Catch::Contains("'shelf-0001'") && Catch::Contains("'start'"));
  wrong = back;
  wrong.problems[0].start[3] = 1.0;  // joint 4 of the Panda is limited to [−3.07, −0.07]
  REQUIRE_THROWS_WITH(wrong.validate(m), Catch::Contains("panda_joint4"));
  wrong = back;
  wrong.problems[0].goal.frame = "nowhere";
  REQUIRE_THROWS_WITH(wrong.validate(m), Catch::Contains("'goal.frame'"));
  // A failed save leaves the previous file intact.
  const std::string before = [&] { std::ifstream in(path); std::stringstream ss; ss << in.rdbuf(); return ss.str(); }();
  REQUIRE_THROWS_AS(save_problem_set(set, "/nonexistent-dir/x.json"), Error);
  REQUIRE(before == [&] { std::ifstream in(path); std::stringstream ss; ss << in.rdbuf(); return ss.str(); }());
  std::remove(path.c_str());
}

TEST_CASE("scenes: deterministic per seed, with the thesis's numbers", "[sim][scenes]") {
  auto same = [](const World& a, const World& b) {
    if (a.size() != b.size()) return false;
    for (int k = 0; k < a.size(); ++k)
      if ((a.obstacles()[k].X_WO.matrix() - b.obstacles()[k].X_WO.matrix()).norm() != 0.0 ||
          (a.obstacles()[k].size - b.obstacles()[k].size).norm() != 0.0)
        return false;
    return true;
  };
  for (std::uint64_t seed : {1ull, 2ull, 3ull}) {
    SceneRng r1(seed), r2(seed), r3(seed + 100);
    const World f1 = cuboid_forest(r1), f2 = cuboid_forest(r2), f3 = cuboid_forest(r3);
    REQUIRE(same(f1, f2));
    REQUIRE_FALSE(same(f1, f3));
    const ForestParams fp;
    for (const Obstacle& o : f1.obstacles()) {
      REQUIRE(o.size.z() >= fp.height_min);  // vertically stretched
      REQUIRE(o.size.z() > o.size.x());
      REQUIRE(o.X_WO.translation().head<2>().norm() >= fp.base_clearance);  // none near the base
      REQUIRE(std::abs(o.X_WO.linear()(2, 2) - 1.0) < 1e-12);  // rotated about z only
    }
    SceneRng r4(seed);
    const World fl = flying_cuboids(r4);
    REQUIRE(fl.size() >= 10);
    REQUIRE(fl.size() <= 12);
    for (const Obstacle& o : fl.obstacles()) {
      const double r = o.X_WO.translation().norm();
      REQUIRE(r >= 0.3 - 1e-12);
      REQUIRE(r <= 1.2 + 1e-12);
    }
    SceneRng r5(seed);
    const World sh = shelves(r5);
    // Four shelves: levels are the boards of full width; their spacing within each shelf is 0.2–0.4 m
    // (the top board closes the shelf and may sit closer).
    std::vector<std::vector<double>> levels(4);
    for (const Obstacle& o : sh.obstacles()) {
      if (std::abs(o.size.z() - 0.02) > 1e-12 || std::abs(o.size.y() - 0.8) > 1e-12) continue;
      const Eigen::Vector3d c = o.X_WO.translation();
      const int side = std::abs(c.x()) > std::abs(c.y()) ? (c.x() > 0 ? 0 : 1) : (c.y() > 0 ? 2 : 3);
      levels[side].push_back(c.z());
    }
    for (auto& l : levels) {
      REQUIRE(l.size() >= 3);
      std::sort(l.begin(), l.end());
      REQUIRE(l.front() >= 0.2 - 1e-12);
      REQUIRE(l.front() <= 0.4 + 1e-12);
      for (std::size_t k = 1; k + 1 < l.size(); ++k) {
        REQUIRE(l[k] - l[k - 1] >= 0.2 - 1e-12);
        REQUIRE(l[k] - l[k - 1] <= 0.4 + 1e-12);
      }
    }
  }
}

TEST_CASE("scenes: rejection-sampled start and goal are free and within limits", "[sim][scenes]") {
  const RobotModel<7>& m = bundled_panda();
  KinematicsData<7> kin(m);
  CollisionChecker<7> cc(m);
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    SceneRng rng(seed);
    Problem p = sample_problem(m, cuboid_forest(rng), "panda_hand", rng, "forest");
    ProblemSet set{"panda", {p}};
    set.validate(m);  // start within limits, frame exists
    for (const std::vector<double>* q : {&p.start, &p.goal.configuration}) {
      forward_kinematics(m, kin, Vec<7>(Eigen::Map<const Vec<7>>(q->data())));
      sphere_kinematics(m, kin);
      REQUIRE_FALSE(cc.check(kin, p.world).any());
      REQUIRE(sphere_clearance(m, kin, p.world) >= SamplingParams{}.clearance);
    }
    // The goal pose is the FK of the goal configuration.
    forward_kinematics(m, kin, Vec<7>(Eigen::Map<const Vec<7>>(p.goal.configuration.data())));
    REQUIRE((frame_pose(m, kin, m.frame_index("panda_hand")).matrix() - p.goal.X_BG.matrix()).norm() < 1e-12);
  }
}

TEST_CASE("evaluation: keypoint error, a free-space rollout in both modes, a forced collision", "[sim][eval]") {
  const RobotModel<7>& m = bundled_panda();
  const KeypointBox box = KeypointBox::panda_hand();
  Eigen::Isometry3d A = Eigen::Isometry3d::Identity(), B = A;
  REQUIRE(box.error(A, B) == 0.0);
  B.translation() = Eigen::Vector3d(0.03, -0.04, 0);
  REQUIRE(box.error(A, B) == Approx(0.05));  // a pure translation moves every corner by its length
  B = A;
  B.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();  // half turn about the box axis
  REQUIRE(box.error(A, B) == Approx(2.0 * std::hypot(0.032, 0.104)));
  // A reachable goal in free space: both modes succeed without collision; dynamics tracks closely.
  Problem p;
  p.name = "free";
  p.start.assign(m.q_neutral.data(), m.q_neutral.data() + 7);
  p.goal.frame = "panda_hand";
  p.goal.X_BG = ee_pose(m, Vec<7>(m.q_neutral));
  p.goal.X_BG.translation() += Eigen::Vector3d(0.1, -0.2, -0.15);
  EvalOptions opt;
  opt.keypoints = box;
  for (bool dynamics : {false, true}) {
    opt.dynamics = dynamics;
    const ProblemResult r = evaluate_problem(m, FabricParams{}, p, opt);
    INFO("dynamics " << dynamics);
    REQUIRE(r.success_strict);
    REQUIRE(r.success_keypoint);
    REQUIRE(r.time_to_keypoint <= r.time_to_goal);
    REQUIRE_FALSE(r.collision_world);
    REQUIRE(r.path_length >= 0.25 - 0.01);  // at least the straight-line distance
    REQUIRE(r.path_length < 1.0);
    REQUIRE(r.reaction_time > 0);
    REQUIRE(r.duration == Approx(r.time_to_goal));  // the rollout stops at the goal
  }
  // A box through the arm at the start: a world collision ends the rollout at once, no success.
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = ee_pose(m, Vec<7>(m.q_neutral)).translation();
  p.world.add(Obstacle::box(Eigen::Vector3d(0.3, 0.3, 0.3), X));
  for (bool dynamics : {false, true}) {
    opt.dynamics = dynamics;
    const ProblemResult r = evaluate_problem(m, FabricParams{}, p, opt);
    REQUIRE(r.collision_world);
    REQUIRE_FALSE(r.success_strict);
    REQUIRE(r.duration <= 1.0 / 60.0 + 1e-12);
  }
  const EvalSummary s = summarize({evaluate_problem(m, FabricParams{}, p, opt)});
  REQUIRE(s.collision == 1.0);
  REQUIRE(s.success_strict == 0.0);
  // A goal configuration inside the box has negative clearance; without obstacles the goal is reached.
  p.goal.configuration = p.start;
  REQUIRE(evaluate_problem(m, FabricParams{}, p, opt).goal_clearance < 0);
  opt.without_obstacles = true;
  const ProblemResult free = evaluate_problem(m, FabricParams{}, p, opt);
  REQUIRE_FALSE(free.collision_world);
  REQUIRE(free.success_strict);
}
