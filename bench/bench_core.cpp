// Spec-algebra benchmark: a 7-DOF tree of 3 end-effector attractor points + a joint attractor +
// 100 barrier terms, with given (precomputed) Jacobians, evaluated and energized, forced, damped.
#include <fabrics/core/core.hpp>

#include <benchmark/benchmark.h>

#include "isa.hpp"

#include <random>
#include <vector>

namespace {

using namespace fabrics;
constexpr int N = 7;

/// A map whose state is given (as a robot's kinematics pass would leave it).
template <int D>
struct GivenMap {
  static constexpr int dim = D;
  TaskState<D, N> state;
  template <class Ctx>
  void evaluate(const Ctx&, TaskState<D, N>& out) const { out = state; }
};

/// A batch of given scalar distance states.
struct GivenBatch : BatchMapTag {
  static constexpr int dim = 1;
  std::vector<TaskState<1, N>> states;
  int size() const { return static_cast<int>(states.size()); }
  template <class Ctx>
  void evaluate(const Ctx&, int k, TaskState<1, N>& out) const { out = states[k]; }
};

template <int D>
TaskState<D, N> random_state(std::mt19937_64& rng, const Vec<N>& qd) {
  std::uniform_real_distribution<double> u(-1, 1);
  TaskState<D, N> s;
  for (int i = 0; i < D; ++i) {
    s.x[i] = u(rng);
    s.Jdot_qdot[i] = u(rng);
    for (int j = 0; j < N; ++j) s.J(i, j) = u(rng);
  }
  s.xd = s.J * qd;
  return s;
}

void BM_FabricTree_3Points_Joint_100Barriers(benchmark::State& bench) {
  std::mt19937_64 rng(7);
  const Vec<N> q = Vec<N>::Constant(0.1), qd = Vec<N>::Constant(0.2);
  GivenMap<3> p0{random_state<3>(rng, qd)}, p1{random_state<3>(rng, qd)}, p2{random_state<3>(rng, qd)};
  GivenBatch barriers;
  barriers.states.reserve(100);
  for (int k = 0; k < 100; ++k) {
    TaskState<1, N> s = random_state<1>(rng, qd);
    s.x[0] = 0.05 + 0.5 * std::abs(s.x[0]);
    barriers.states.push_back(s);
  }
  const Term<AttractorGeometry<3>, TanhMassEnergy<3>> point_term(
      AttractorGeometry<3>(LogCoshPotential<3>(80.0, 10.0)), TanhMassEnergy<3>(TanhMassParams{1.0, 15.0, 10.0, 0.2, 1e-3}));
  const Term<AttractorGeometry<N>, IsotropicEnergy<N>> joint_term(AttractorGeometry<N>(LogCoshPotential<N>(1.0, 2.0)),
                                                                  IsotropicEnergy<N>(0.5));
  const Term<BarrierGeometry, BarrierEnergy> barrier_term(
      BarrierGeometry(BarrierPotential(BarrierParams{10.0, 800.0, 20.0, 0.25, 1e-3})), BarrierEnergy(1.0));
  const LogCoshPotential<3> point_forcing(10.0, 10.0);
  const LogCoshPotential<N> joint_forcing(1.0, 2.0);
  const BarrierPotential barrier_forcing(BarrierParams{0.05, 0.0, 20.0, 0.0, 1e-3});
  const auto fabric =
      damp(force(energize(pull(p0, point_term) + pull(p1, point_term) + pull(p2, point_term) +
                          pull(IdentityMap<N>{}, joint_term) + pull(barriers, barrier_term)),
                 pull(p0, point_forcing) + pull(p1, point_forcing) + pull(p2, point_forcing) +
                     pull(IdentityMap<N>{}, joint_forcing) + pull(barriers, barrier_forcing)),
           10.0);
  Workspace<N> ws;
  const JointState<N> ctx{q, qd};
  for (auto _ : bench) {
    benchmark::DoNotOptimize(fabric.evaluate(ctx, ws).f.data());
    benchmark::ClobberMemory();
  }
  bench.counters["terms"] = 104;
}
BENCHMARK(BM_FabricTree_3Points_Joint_100Barriers);

}  // namespace

BENCHMARK_MAIN();
