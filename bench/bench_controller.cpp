// Fabric step and simulator benchmarks (Release): kinematics + every component + energize + limit + integrate, for
// the Panda with 0, 10 and 40 box obstacles around it and for the UR5e. The state follows a fixed
// rollout so the active barrier counts are realistic; the benchmark replays its states.
#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/simulator.hpp>

#include <benchmark/benchmark.h>

#include "fabric_kernels.hpp"
#include "isa.hpp"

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

/// The benchmarks' goal: 10 cm forward, 25 cm right and 15 cm down of the ready pose's tip.
template <int N>
Eigen::Isometry3d bench_goal(const RobotModel<N>& model) {
  Eigen::Isometry3d goal = ee_pose(model, model.q_neutral);
  goal.translation() += Eigen::Vector3d(0.1, -0.25, -0.15);
  return goal;
}

/// 4 s of the controller's own motion toward bench_goal in \p world, the states the benchmarks replay.
template <int N>
std::vector<FabricState<N>> rollout(FabricController<N>& fabric, const RobotModel<N>& model, const World& world) {
  fabric.set_world(world);
  fabric.set_goal(bench_goal(model));
  std::vector<FabricState<N>> states;
  FabricState<N> s;
  s.q = model.q_neutral;
  for (int k = 0; k < 240; ++k) {
    states.push_back(s);
    s = fabric.step(s, 1.0 / 60.0);
  }
  return states;
}

template <int N>
void run(benchmark::State& st, const RobotModel<N>& model, const World& world, bool energy_check = true) {
  FabricParams params;
  params.control.energy_check = energy_check;
  FabricController<N> fabric(model, params);
  const std::vector<FabricState<N>> states = rollout(fabric, model, world);
  size_t i = 0;
  double pairs = 0, self = 0, limited = 0, evaluations = 0, reused = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(fabric.step(states[i], 1.0 / 60.0).q.data());
    pairs += fabric.diagnostics().components.obstacle_pairs;
    self += fabric.diagnostics().components.self_pairs;
    limited += fabric.diagnostics().alpha_limit > 0;
    evaluations += fabric.diagnostics().energy_evaluations;
    reused += fabric.diagnostics().reused_evaluation;
    if (++i == states.size()) i = 0;
  }
  // steps whose own evaluation was the previous energy check's (ControlParams::reuse_evaluation):
  // the replayed states are the rollout's, each the step before's result
  st.counters["reused"] = benchmark::Counter(reused, benchmark::Counter::kAvgIterations);
  st.counters["energy_evaluations"] = benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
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

// The energy check's cost (ControlParams::energy_check): the default Panda step without and with it.
void BM_PandaStepEnergyCheck(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  const World w = boxes(static_cast<int>(st.range(0)), 11);
  run<7>(st, panda, w, st.range(1) != 0);
}
BENCHMARK(BM_PandaStepEnergyCheck)->Args({0, 0})->Args({0, 1})->Args({10, 0})->Args({10, 1})->ArgNames({"obstacles", "energy_check"});

void BM_UR5eStep(benchmark::State& st) {
  static const RobotModel<6> ur5e = robots::ur5e();
  const World w = boxes(static_cast<int>(st.range(0)), 12);
  run<6>(st, ur5e, w);
}
BENCHMARK(BM_UR5eStep)->Arg(0)->Arg(10)->ArgName("obstacles");

// Where a Panda step's time goes, 10 boxes, the same replayed states, stages cumulative:
// part 0 the kinematics pass (TickKinematics::update: FK, sphere positions, Jacobians, J̇q̇,
// velocities), part 1 + every component's task states (attractor points, the obstacle, self and
// limit pair batches), part 2 + the tree (pullbacks, batched barriers, energize, force, damp),
// part 3 + the second line (the (Mₑ + αI) limiter, the joint box, the clearance guard's gather and
// projections; BM_PandaLimiter has the limiter alone). The step without the energy check
// (BM_PandaStepEnergyCheck/obstacles:10/energy_check:0) minus part 3 is the diagnostics and integration.
/// The Panda's five components among 10 boxes with the benchmarks' goal, and the replayed states.
struct PandaComponents {
  const RobotModel<7>& panda;
  const World w = boxes(10, 11);
  const std::vector<FabricState<7>> states;
  const FabricParams p;
  TickKinematics<7> tick{panda};
  EeAttractor<7> ee{panda, p.ee};
  JointAttractor<7> joint{panda, p.joint};
  ObstacleRepulsion<7> obstacles{panda, p.obstacle};
  SelfRepulsion<7> self{panda, p.self};
  LimitRepulsion<7> limits{panda, p.limits};
  explicit PandaComponents(const RobotModel<7>& model) : panda(model), states(replay(model, w)) {
    tick.set_world(&w);
    obstacles.reserve(w);
    ee.set_goal(bench_goal(panda), panda.tip_frame);
    obstacles.set_goal_pose(bench_goal(panda), panda.tip_frame);  // the goal approach, as FabricController::set_goal
  }
  static std::vector<FabricState<7>> replay(const RobotModel<7>& model, const World& world) {
    FabricController<7> fabric(model);
    return rollout(fabric, model, world);
  }
};

void BM_PandaStepParts(benchmark::State& st) {
  static const RobotModel<7> model = robots::panda();
  PandaComponents c(model);
  const RobotModel<7>& panda = c.panda;
  const std::vector<FabricState<7>>& states = c.states;
  const FabricParams& p = c.p;
  TickKinematics<7>& tick = c.tick;
  EeAttractor<7>& ee = c.ee;
  JointAttractor<7>& joint = c.joint;
  ObstacleRepulsion<7>& obstacles = c.obstacles;
  SelfRepulsion<7>& self = c.self;
  LimitRepulsion<7>& limits = c.limits;
  const auto tree = damp(force(energize(ee.geometry() + joint.geometry() + obstacles.geometry() + self.geometry() + limits.geometry()),
                               ee.forcing() + joint.forcing() + obstacles.forcing() + self.forcing() + limits.forcing()),
                         MetricDamping{p.control.damping, p.control.metric_damping});
  Workspace<7> ws;
  const double dt = 1.0 / 60.0;
  const Vec<7> bound = acceleration_bound(panda, dt);
  ClearanceGuardData<7> guard;
  guard.reserve(obstacles.pairs().capacity() + self.pairs().capacity());
  const int part = static_cast<int>(st.range(0));
  size_t i = 0;
  double pairs = 0, self_pairs = 0, limit_pairs = 0, guarded = 0;
  for (auto _ : st) {
    const FabricState<7>& s = states[i];
    tick.update(s.q, s.qd);
    if (part >= 1) {
      ee.update(tick);
      obstacles.update(tick);
      self.update(tick);
      limits.update(tick);
    }
    if (part >= 2) benchmark::DoNotOptimize(tree.evaluate(JointState<7>{s.q, s.qd}, ws).f.data());
    if (part >= 3) {  // the second line: (Mₑ + αI) limiter, joint box, clearance guard (gather + projections)
      const LimitedAcceleration<7> r = limit_acceleration(ws.M, ws.f, bound);
      Vec<7> a = r.qdd, lo, hi;
      joint_box(panda, s.q, s.qd, dt, bound, Vec<7>(p.control.velocity_scale * panda.qd_max), lo, hi);
      guard.clear();
      guard_gather(guard, obstacles.pairs(), dt, bound, p.control.guard);
      guard_gather(guard, self.pairs(), dt, bound, p.control.guard);
      guarded += guard_project(guard, lo, hi, p.control.guard, a);
      benchmark::DoNotOptimize(a.data());
    }
    benchmark::DoNotOptimize(tick.kin.sphere_centers.data());
    pairs += obstacles.pairs().size();
    self_pairs += self.pairs().size();
    limit_pairs += limits.pairs().size();
    if (++i == states.size()) i = 0;
  }
  // every pair of the batches (approaching within activation, or within the forcing range)
  st.counters["obstacle_batch"] = benchmark::Counter(pairs, benchmark::Counter::kAvgIterations);
  st.counters["self_batch"] = benchmark::Counter(self_pairs, benchmark::Counter::kAvgIterations);
  st.counters["limit_batch"] = benchmark::Counter(limit_pairs, benchmark::Counter::kAvgIterations);
  if (part >= 3) st.counters["guarded"] = benchmark::Counter(guarded, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_PandaStepParts)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->ArgName("part");

// Part 1 of BM_PandaStepParts component by component (same scene, states and goal): the kinematics
// pass plus one component's update — 0 the attractors (end-effector and joint), 1 the obstacle
// pairs (with the goal approach), 2 the self pairs, 3 the joint limits. Subtract part 0 of
// BM_PandaStepParts (the same run) for the component alone.
void BM_PandaComponentUpdate(benchmark::State& st) {
  static const RobotModel<7> model = robots::panda();
  PandaComponents c(model);
  const int component = static_cast<int>(st.range(0));
  size_t i = 0;
  for (auto _ : st) {
    const FabricState<7>& s = c.states[i];
    c.tick.update(s.q, s.qd);
    switch (component) {
      case 0:
        c.ee.update(c.tick);
        c.joint.update(c.tick);
        break;
      case 1: c.obstacles.update(c.tick); break;
      case 2: c.self.update(c.tick); break;
      default: c.limits.update(c.tick); break;
    }
    benchmark::DoNotOptimize(c.tick.kin.sphere_centers.data());
    if (++i == c.states.size()) i = 0;
  }
}
BENCHMARK(BM_PandaComponentUpdate)->DenseRange(0, 3)->ArgName("component");

// The batched barrier kernels alone (core/pair_batch.hpp): the barrier term with its pullback
// (range 0) and the forcing copy (range 1) over 560 pairs spread over the barrier's range, two in
// three approaching — the size of a 10-box step's batches. Time per pair: divide by 560.
void BM_BarrierKernel(benchmark::State& st) {
  const int n = 560;
  PairBatch<7> b(n);
  for (int i = 0; i < n; ++i) b.row(b.push(0.01 + 0.5 * i / n, (i % 3) - 1.0, 0.1)).setConstant(0.1 * (i % 7));
  const ObstacleRepulsionParams op;
  BarrierParams f = op.forcing;
  f.cutoff = op.forcing_range;
  const BarrierPotential forcing(f);
  const BarrierTerm term(BarrierGeometry(BarrierPotential(op.barrier)), BarrierEnergy(op.metric, op.barrier.floor, op.activation));
  const JointState<7> ctx{Vec<7>::Zero(), Vec<7>::Zero()};
  Workspace<7> ws;
  ws.reset();
  for (auto _ : st) {
    if (st.range(0) == 0)
      pull(b, term).accumulate(ctx, ws);
    else
      pull(b, forcing).accumulate(ctx, ws);
    benchmark::DoNotOptimize(ws.psi);
    benchmark::DoNotOptimize(ws.M.data());
  }
  st.counters["ns_per_pair"] = benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BarrierKernel)->Arg(0)->Arg(1)->ArgName("forcing");

/// The metric and force of the fabric at each replayed state (Panda or UR5e among \p world).
template <int N>
std::vector<std::pair<Mat<N, N>, Vec<N>>> replayed_metrics(const RobotModel<N>& model, const World& world) {
  FabricController<N> fabric(model);
  const std::vector<FabricState<N>> states = rollout(fabric, model, world);
  std::vector<std::pair<Mat<N, N>, Vec<N>>> mf;
  for (const FabricState<N>& s : states) {
    (void)fabric.step(s, 1.0 / 60.0);  // evaluates at s: its workspace is the metric and force there
    mf.emplace_back(fabric.workspace().M, fabric.workspace().f);
  }
  return mf;
}

// The (Mₑ + αI) limiter alone (control/limits.hpp) on the metric and force of the replayed
// states (Panda and UR5e, 0 and 10 boxes): one LDLᵀ solve where the fabric's acceleration is inside
// the bound, the search for α where it is not ("limiting"; "trials": factorisations a limiting tick).
template <int N>
void limiter(benchmark::State& st, const RobotModel<N>& model, const World& world) {
  const std::vector<std::pair<Mat<N, N>, Vec<N>>> mf = replayed_metrics(model, world);
  const Vec<N> bound = acceleration_bound(model, 1.0 / 60.0);
  size_t i = 0;
  double limited = 0, trials = 0;
  for (auto _ : st) {
    const LimitedAcceleration<N> r = limit_acceleration(mf[i].first, mf[i].second, bound);
    benchmark::DoNotOptimize(r.qdd.data());
    limited += r.alpha > 0;
    trials += r.alpha > 0 ? r.trials : 0;
    if (++i == mf.size()) i = 0;
  }
  st.counters["limiting"] = benchmark::Counter(limited, benchmark::Counter::kAvgIterations);
  st.counters["trials"] = limited > 0 ? trials / limited : 0.0;
}
void BM_PandaLimiter(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  limiter<7>(st, panda, boxes(static_cast<int>(st.range(0)), 11));
}
BENCHMARK(BM_PandaLimiter)->Arg(0)->Arg(10)->ArgName("obstacles");
void BM_UR5eLimiter(benchmark::State& st) {
  static const RobotModel<6> ur5e = robots::ur5e();
  limiter<6>(st, ur5e, boxes(static_cast<int>(st.range(0)), 12));
}
BENCHMARK(BM_UR5eLimiter)->Arg(0)->Arg(10)->ArgName("obstacles");

// One factorisation and solve of the Panda's 7×7 metric (10 boxes, the replayed states, shifted by
// a different α each time): Eigen's LLT (range 0) and the limiter's internal::SmallLDLT (range 1).
void BM_PandaFactor(benchmark::State& st) {
  static const RobotModel<7> panda = robots::panda();
  static const std::vector<std::pair<Mat<7, 7>, Vec<7>>> mf = replayed_metrics(panda, boxes(10, 11));
  size_t i = 0;
  double alpha = 0.0;
  for (auto _ : st) {
    const Mat<7, 7>& M = mf[i].first;
    const Vec<7>& f = mf[i].second;
    Vec<7> x;
    if (st.range(0) == 0) {
      x = Eigen::LLT<Mat<7, 7>>(M + alpha * Mat<7, 7>::Identity()).solve(f);
    } else {
      internal::SmallLDLT<7> ldlt;
      benchmark::DoNotOptimize(ldlt.compute(M, alpha));
      x = ldlt.solve(f);
    }
    benchmark::DoNotOptimize(x.data());
    alpha = alpha < 10.0 ? alpha + 0.01 : 0.0;
    if (++i == mf.size()) i = 0;
  }
}
BENCHMARK(BM_PandaFactor)->Arg(0)->Arg(1)->ArgName("small_ldlt");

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
