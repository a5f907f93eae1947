// Fabric step and simulator benchmarks (Release): kinematics + every component + energize + limit + integrate, for
// the Panda with 0, 10 and 40 box obstacles around it and for the UR5e. The state follows a fixed
// rollout so the active barrier counts are realistic; the benchmark replays its states.
#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/simulator.hpp>

#include <benchmark/benchmark.h>

#include <random>

namespace {

using namespace fabrics;

/// n boxes scattered in front of and around the arm, away from its ready pose.
World boxes(int n, unsigned seed) {
  World w;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  while (w.size() < n) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0.55 + 0.35 * u(rng), 0.6 * u(rng), 0.4 + 0.4 * u(rng));
    X.linear() = Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d size(0.05 + 0.05 * std::abs(u(rng)), 0.05 + 0.05 * std::abs(u(rng)), 0.1 + 0.1 * std::abs(u(rng)));
    if ((X.translation() - Eigen::Vector3d(0.3, 0, 0.5)).norm() < 0.3) continue;  // keep the start free
    w.add(Obstacle::box(size, X));
  }
  return w;
}

template <int N>
void run(benchmark::State& st, const RobotModel<N>& model, const World& world) {
  FabricController<N> fabric(model);
  fabric.set_world(world);
  Eigen::Isometry3d goal = ee_pose(model, model.q_neutral);
  goal.translation() += Eigen::Vector3d(0.1, -0.25, -0.15);
  fabric.set_goal(goal);
  std::vector<FabricState<N>> states;
  FabricState<N> s;
  s.q = model.q_neutral;
  for (int k = 0; k < 240; ++k) {  // 4 s of motion, replayed
    states.push_back(s);
    s = fabric.step(s, 1.0 / 60.0);
  }
  size_t i = 0;
  double pairs = 0, self = 0, limited = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(fabric.step(states[i], 1.0 / 60.0).q.data());
    pairs += fabric.diagnostics().components.obstacle_pairs;
    self += fabric.diagnostics().components.self_pairs;
    limited += fabric.diagnostics().alpha_limit > 0;
    if (++i == states.size()) i = 0;
  }
  st.counters["obstacle_pairs"] = benchmark::Counter(pairs, benchmark::Counter::kAvgIterations);
  st.counters["self_pairs"] = benchmark::Counter(self, benchmark::Counter::kAvgIterations);
  st.counters["limiting"] = benchmark::Counter(limited, benchmark::Counter::kAvgIterations);
}

void BM_PandaStep(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  const World w = boxes(static_cast<int>(st.range(0)), 11);
  run<7>(st, panda, w);
}
BENCHMARK(BM_PandaStep)->Arg(0)->Arg(10)->Arg(40)->ArgName("obstacles");

void BM_UR5eStep(benchmark::State& st) {
  static const RobotModel<6> ur5e = robots::ur5e();
  const World w = boxes(static_cast<int>(st.range(0)), 12);
  run<6>(st, ur5e, w);
}
BENCHMARK(BM_UR5eStep)->Arg(0)->Arg(10)->ArgName("obstacles");

// Simulator step of the Panda at 1 kHz: computed-torque tracking (RNEA) + ABA + integration, without
// the collision monitor.
void BM_PandaSimStep(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  SimParams<7> p;
  p.collisions = false;
  Simulator<7> sim(panda, p);
  FabricState<7> d{panda.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()};
  for (auto _ : st) benchmark::DoNotOptimize(sim.track(d));
}
BENCHMARK(BM_PandaSimStep);

// Collision monitor per step (kinematics of all spheres + FCL world and self checks) with n boxes.
void BM_PandaCollisionMonitor(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  World w = boxes(static_cast<int>(st.range(0)), 11);
  Simulator<7> sim(panda);
  sim.set_world(&w);
  FabricState<7> d{panda.q_neutral, Vec<7>::Zero(), Vec<7>::Zero()};
  KinematicsData<7> kin(panda);
  CollisionChecker<7> cc(panda);
  forward_kinematics(panda, kin, Vec<7>(panda.q_neutral));
  for (auto _ : st) {
    forward_kinematics(panda, kin, sim.q());
    sphere_kinematics(panda, kin);
    benchmark::DoNotOptimize(cc.check(kin, w));
  }
}
BENCHMARK(BM_PandaCollisionMonitor)->Arg(10)->Arg(40)->ArgName("obstacles");

}  // namespace

BENCHMARK_MAIN();
