// Robot-layer benchmarks (Release): forward kinematics of all links, positions + Jacobians of all
// collision-sphere centres (what a fabric step needs), J̇q̇ of all spheres, RNEA, CRBA, ABA —
// for the bundled Panda (7 DOF) and UR5e (6 DOF).
#include <fabrics/robot/dynamics.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robots/robots.hpp>

#include <benchmark/benchmark.h>

#include "isa.hpp"

namespace {

using namespace fabrics;

template <int N>
const RobotModel<N>& model();
template <>
const RobotModel<7>& model<7>() {
  static const RobotModel<7> m = robots::panda();
  return m;
}
template <>
const RobotModel<6>& model<6>() {
  static const RobotModel<6> m = robots::ur5e();
  return m;
}

template <int N>
Vec<N> config(double phase) {
  Vec<N> q;
  for (int i = 0; i < N; ++i) q[i] = 0.3 * std::sin(1.7 * i + phase);
  return q;
}

template <int N>
void BM_ForwardKinematics(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  KinematicsData<N> d(m);
  const Vec<N> q = config<N>(0.1);
  for (auto _ : st) {
    forward_kinematics(m, d, q);
    benchmark::DoNotOptimize(d.X_BL[N - 1].data());
  }
}

template <int N>
void BM_SpherePositionsJacobians(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  KinematicsData<N> d(m);
  const Vec<N> q = config<N>(0.2);
  for (auto _ : st) {
    forward_kinematics(m, d, q);
    sphere_kinematics(m, d);
    benchmark::DoNotOptimize(d.sphere_J[2].data());
  }
  st.counters["spheres"] = static_cast<double>(m.spheres.size());
}

template <int N>
void BM_SphereJdotQdot(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  KinematicsData<N> d(m);
  const Vec<N> q = config<N>(0.3), qd = config<N>(1.3);
  for (auto _ : st) {
    forward_kinematics(m, d, q, qd);
    sphere_kinematics(m, d);
    sphere_jdot_qdot(m, d);
    benchmark::DoNotOptimize(d.sphere_jdot_qdot.data());
  }
}

template <int N>
void BM_Rnea(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  DynamicsData<N> d(m);
  const Vec<N> q = config<N>(0.4), qd = config<N>(1.4), qdd = config<N>(2.4);
  for (auto _ : st) benchmark::DoNotOptimize(rnea(m, d, q, qd, qdd).data());
}

template <int N>
void BM_Crba(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  DynamicsData<N> d(m);
  const Vec<N> q = config<N>(0.5);
  for (auto _ : st) benchmark::DoNotOptimize(crba(m, d, q).data());
}

template <int N>
void BM_Aba(benchmark::State& st) {
  const RobotModel<N>& m = model<N>();
  DynamicsData<N> d(m);
  const Vec<N> q = config<N>(0.6), qd = config<N>(1.6), tau = config<N>(2.6);
  for (auto _ : st) benchmark::DoNotOptimize(aba(m, d, q, qd, tau).data());
}

BENCHMARK_TEMPLATE(BM_ForwardKinematics, 7)->Name("Panda/FK_all_links");
BENCHMARK_TEMPLATE(BM_SpherePositionsJacobians, 7)->Name("Panda/sphere_positions_jacobians");
BENCHMARK_TEMPLATE(BM_SphereJdotQdot, 7)->Name("Panda/sphere_kinematics_with_jdot_qdot");
BENCHMARK_TEMPLATE(BM_Rnea, 7)->Name("Panda/RNEA");
BENCHMARK_TEMPLATE(BM_Crba, 7)->Name("Panda/CRBA");
BENCHMARK_TEMPLATE(BM_Aba, 7)->Name("Panda/ABA");
BENCHMARK_TEMPLATE(BM_ForwardKinematics, 6)->Name("UR5e/FK_all_links");
BENCHMARK_TEMPLATE(BM_SpherePositionsJacobians, 6)->Name("UR5e/sphere_positions_jacobians");
BENCHMARK_TEMPLATE(BM_SphereJdotQdot, 6)->Name("UR5e/sphere_kinematics_with_jdot_qdot");
BENCHMARK_TEMPLATE(BM_Rnea, 6)->Name("UR5e/RNEA");
BENCHMARK_TEMPLATE(BM_Crba, 6)->Name("UR5e/CRBA");
BENCHMARK_TEMPLATE(BM_Aba, 6)->Name("UR5e/ABA");

}  // namespace

BENCHMARK_MAIN();
