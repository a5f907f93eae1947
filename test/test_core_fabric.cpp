// Fabrics built with the expression templates: energy conservation, path consistency,
// stability of forced + damped fabrics, equality with the eager algebra, no heap allocation.
#include "common.hpp"

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {

using EeTerm = Term<AttractorGeometry<3>, TanhMassEnergy<3>>;
using QTerm = Term<AttractorGeometry<2>, IsotropicEnergy<2>>;
using BarrierTerm = Term<BarrierGeometry, BarrierEnergy>;

/// A planar 2-DOF fabric: a task-space attractor through a nonlinear map to ℝ³, a joint-space
/// attractor, and a batch of barrier terms on nonlinear distances.
struct TwoDofFabric {
  Rng rng{42};
  SmoothMap<3, 2> map{rng};
  QuadraticDistanceBatch<2> barriers{rng, 5};
  EeTerm ee_term{AttractorGeometry<3>(LogCoshPotential<3>(2.0, 3.0, Vec<3>(0.2, -0.1, 0.3))),
                 TanhMassEnergy<3>(TanhMassParams{0.5, 4.0, 5.0, 0.1, 1e-3}, Vec<3>(0.2, -0.1, 0.3))};
  QTerm q_term{AttractorGeometry<2>(LogCoshPotential<2>(1.0, 2.0, Vec<2>(0.1, 0.1))), IsotropicEnergy<2>(0.5)};
  BarrierTerm barrier_term{BarrierGeometry(BarrierPotential(BarrierParams{0.5, 2.0, 10.0, 0.3, 1e-3})),
                           BarrierEnergy(0.8)};
  LogCoshPotential<2> q_potential{3.0, 4.0, Vec<2>(0.15, -0.2)};
  BarrierPotential barrier_potential{BarrierParams{0.02, 0.0, 10.0, 0.0, 1e-3}};
};

template <int N, class Expr>
Vec<N> accel_of(const Expr& e, const Vec<N>& q, const Vec<N>& qd, Workspace<N>& ws) {
  return e.evaluate(JointState<N>{q, qd}, ws).acceleration();
}

/// Position along a polyline at arc length s (linear interpolation).
template <int N>
Vec<N> at_arclength(const std::vector<Vec<N>>& pts, const std::vector<double>& s, double target) {
  auto it = std::lower_bound(s.begin(), s.end(), target);
  if (it == s.begin()) return pts.front();
  if (it == s.end()) return pts.back();
  const size_t i = static_cast<size_t>(it - s.begin());
  const double t = (target - s[i - 1]) / (s[i] - s[i - 1]);
  return (1 - t) * pts[i - 1] + t * pts[i];
}

template <int N, class F>
void trace(Vec<N> q, Vec<N> qd, double dt, int steps, const F& accel, std::vector<Vec<N>>& pts, std::vector<double>& s) {
  pts = {q};
  s = {0.0};
  for (int i = 0; i < steps; ++i) {
    rk4_step<N>(q, qd, dt, accel);
    s.push_back(s.back() + (q - pts.back()).norm());
    pts.push_back(q);
  }
}

}  // namespace

TEST_CASE("energized geometry conserves its energy (unforced, undamped, RK4)", "[core][fabric][theorem]") {
  TwoDofFabric F;
  const auto fabric = energize(pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term));
  Workspace<2> ws;
  auto accel = [&](const Vec<2>& q, const Vec<2>& qd) { return accel_of<2>(fabric, q, qd, ws); };
  Vec<2> q(-0.3, 0.4), qd(0.8, -0.5);
  fabric.evaluate(JointState<2>{q, qd}, ws);
  const double L0 = ws.L;
  REQUIRE(L0 > 0.1);
  double worst = 0, travelled = 0;
  for (int i = 0; i < 1000; ++i) {
    const Vec<2> before = q;
    rk4_step<2>(q, qd, 1e-3, accel);
    travelled += (q - before).norm();
    fabric.evaluate(JointState<2>{q, qd}, ws);
    worst = std::max(worst, std::abs(ws.L - L0) / L0);
  }
  CHECK(travelled > 0.3);  // it really moved (the geometry is not trivial)
  CHECK(worst < 1e-6);

  // Control: the same geometry *without* energization does not conserve Lₑ.
  Workspace<2> wg;
  auto geometry_accel = [&](const Vec<2>& qq, const Vec<2>& qqd) -> Vec<2> {
    const auto g = pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term);
    wg.reset();
    g.accumulate(JointState<2>{qq, qqd}, wg);
    return -pinv_solve<2>(wg.M, wg.g);
  };
  Vec<2> q2(-0.3, 0.4), qd2(0.8, -0.5);
  for (int i = 0; i < 1000; ++i) rk4_step<2>(q2, qd2, 1e-3, geometry_accel);
  fabric.evaluate(JointState<2>{q2, qd2}, ws);
  CHECK(std::abs(ws.L - L0) / L0 > 1e-3);
}

TEST_CASE("energized geometry traces the geometry's path at any speed (path consistency)", "[core][fabric][theorem]") {
  TwoDofFabric F;
  const auto geometry = pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term);
  const auto fabric = energize(geometry);
  Workspace<2> ws;
  auto geometry_accel = [&](const Vec<2>& q, const Vec<2>& qd) -> Vec<2> {
    ws.reset();
    geometry.accumulate(JointState<2>{q, qd}, ws);
    return -pinv_solve<2>(ws.M, ws.g);
  };
  auto fabric_accel = [&](const Vec<2>& q, const Vec<2>& qd) { return accel_of<2>(fabric, q, qd, ws); };
  const Vec<2> q0(-0.3, 0.4), v0(0.6, -0.4);
  std::vector<Vec<2>> p_geo, p_geo_fast, p_fab;
  std::vector<double> s_geo, s_geo_fast, s_fab;
  trace<2>(q0, v0, 1e-3, 3000, geometry_accel, p_geo, s_geo);
  trace<2>(q0, 3.0 * v0, 1e-3 / 3.0, 3000, geometry_accel, p_geo_fast, s_geo_fast);
  trace<2>(q0, 2.0 * v0, 5e-4, 3000, fabric_accel, p_fab, s_fab);
  const double S = std::min({s_geo.back(), s_geo_fast.back(), s_fab.back()});
  REQUIRE(S > 0.3);
  double worst_fast = 0, worst_fab = 0;
  for (double s = 0; s < S; s += S / 50) {
    const Vec<2> a = at_arclength(p_geo, s_geo, s);
    worst_fast = std::max(worst_fast, (at_arclength(p_geo_fast, s_geo_fast, s) - a).norm());
    worst_fab = std::max(worst_fab, (at_arclength(p_fab, s_fab, s) - a).norm());
  }
  CHECK(worst_fast < 1e-5);
  CHECK(worst_fab < 1e-5);
  // Control: a non-homogeneous acceleration (gravity-like constant) is not path consistent.
  auto non_hd2 = [&](const Vec<2>& q, const Vec<2>& qd) -> Vec<2> { return geometry_accel(q, qd) + Vec<2>(0, -1); };
  std::vector<Vec<2>> p1, p2;
  std::vector<double> s1, s2;
  trace<2>(q0, v0, 1e-3, 3000, non_hd2, p1, s1);
  trace<2>(q0, 3.0 * v0, 1e-3 / 3.0, 3000, non_hd2, p2, s2);
  const double S2 = std::min(s1.back(), s2.back());
  CHECK((at_arclength(p1, s1, S2) - at_arclength(p2, s2, S2)).norm() > 1e-3);
}

TEST_CASE("forced, damped fabric: H_e + psi never increases and the state converges to the potential's minimum",
          "[core][fabric][theorem]") {
  TwoDofFabric F;
  const auto fabric = damp(force(energize(pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term) +
                                          pull(F.barriers, F.barrier_term)),
                                 F.q_potential),
                           2.0);
  Workspace<2> ws;
  auto accel = [&](const Vec<2>& q, const Vec<2>& qd) { return accel_of<2>(fabric, q, qd, ws); };
  Vec<2> q(-0.25, 0.3), qd(0.5, 0.5);
  fabric.evaluate(JointState<2>{q, qd}, ws);
  double H = ws.L + ws.psi, worst_rise = 0, min_distance = 1e9;
  const double H0 = H;
  const double dt = 1e-3;
  for (int i = 0; i < 30000; ++i) {
    rk4_step<2>(q, qd, dt, accel);
    fabric.evaluate(JointState<2>{q, qd}, ws);
    const double Hn = ws.L + ws.psi;
    worst_rise = std::max(worst_rise, Hn - H);
    H = Hn;
    for (int k = 0; k < F.barriers.size(); ++k) {
      TaskState<1, 2> ts;
      F.barriers.evaluate(JointState<2>{q, qd}, k, ts);
      min_distance = std::min(min_distance, ts.x[0]);
    }
  }
  CHECK(worst_rise < 1e-8 * H0);
  CHECK(H < 1e-6 * H0 + F.q_potential.value(F.q_potential.target()) + 1e-9);
  CHECK((q - F.q_potential.target()).norm() < 1e-4);
  CHECK(qd.norm() < 1e-4);
  CHECK(min_distance > 0);
}

TEST_CASE("expression-template evaluation equals the eager spec algebra", "[core][fabric][expressions]") {
  TwoDofFabric F;
  const LogCoshPotential<3> ee_potential(1.5, 2.0, Vec<3>(0.1, 0.0, -0.2));
  Mat<2, 2> B;
  B << 3.0, 0.5, 0.5, 2.0;
  const auto fabric = damp(force(energize(pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term) +
                                          pull(F.barriers, F.barrier_term)),
                                 pull(F.map, ee_potential) + pull(IdentityMap<2>{}, F.q_potential) +
                                     pull(F.barriers, F.barrier_potential)),
                           B);
  Rng rng(21);
  int checked_barriers = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const Vec<2> q = random_mat<2, 1>(rng, -0.5, 0.5), qd = random_mat<2, 1>(rng, -1, 1);
    const JointState<2> ctx{q, qd};
    // eager
    Spec<2> E = Spec<2>::Zero(), G = Spec<2>::Zero();
    Vec<2> grad = Vec<2>::Zero();
    auto add = [&](const auto& term, const auto& ts) {
      const auto ee = term.energy().eval(ts.x, ts.xd);
      const auto h = term.geometry().h2(ts.x, ts.xd);
      using S = Spec<std::decay_t<decltype(ts.x)>::RowsAtCompileTime>;
      E += pullback(S{ee.M, ee.f}, ts.J, ts.Jdot_qdot);
      G += pullback(S{ee.M, ee.M * h}, ts.J, ts.Jdot_qdot);
    };
    TaskState<3, 2> t3;
    F.map.evaluate(ctx, t3);
    add(F.ee_term, t3);
    grad += t3.J.transpose() * ee_potential.gradient(t3.x);
    TaskState<2, 2> t2;
    IdentityMap<2>{}.evaluate(ctx, t2);
    add(F.q_term, t2);
    grad += F.q_potential.gradient(q);
    for (int k = 0; k < F.barriers.size(); ++k) {
      TaskState<1, 2> t1;
      F.barriers.evaluate(ctx, k, t1);
      checked_barriers += t1.xd[0] < 0;
      add(F.barrier_term, t1);
      grad += t1.J.transpose() * F.barrier_potential.gradient(t1.x);
    }
    const Spec<2> eager = damp(force(energize(G, E, qd), grad), B, qd);
    const Spec<2> lazy = fabric.eval(ctx);
    CHECK(rel_err(lazy.M, eager.M) < 1e-12);
    CHECK(rel_err(lazy.f, eager.f) < 1e-12);
  }
  CHECK(checked_barriers > 50);  // approaching barriers (non-zero metric) were exercised
}

TEST_CASE("expression leaves passed as lvalues are referenced, temporaries are copied", "[core][expressions]") {
  TwoDofFabric F;
  const auto by_ref = energize(pull(IdentityMap<2>{}, F.q_term));
  const auto by_value = energize(pull(IdentityMap<2>{}, QTerm(F.q_term)));
  const JointState<2> ctx{Vec<2>(0.3, 0.2), Vec<2>(0.1, -0.4)};
  const Spec<2> before = by_ref.eval(ctx);
  F.q_term.geometry().potential().set_target(Vec<2>(-1.0, 1.0));
  CHECK(rel_err(by_ref.eval(ctx).f, before.f) > 1e-3);    // sees the new target
  CHECK(rel_err(by_value.eval(ctx).f, before.f) < 1e-15);  // its own copy
}

TEST_CASE("evaluating a fabric tree does not allocate", "[core][fabric][alloc]") {
  TwoDofFabric F;
  const auto fabric = damp(force(energize(pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term) +
                                          pull(F.barriers, F.barrier_term)),
                                 F.q_potential),
                           2.0);
  Workspace<2> ws;
  const JointState<2> ctx{Vec<2>(0.1, 0.2), Vec<2>(-0.3, 0.4)};
  Eigen::internal::set_is_malloc_allowed(false);
  bool threw = false;
  try {
    for (int i = 0; i < 10; ++i) {
      const Workspace<2>& r = fabric.evaluate(ctx, ws);
      if (!r.acceleration().allFinite()) threw = true;
    }
  } catch (...) {
    threw = true;
  }
  // Control: the guard does fire on a heap allocation.
  bool guard_fired = false;
  try {
    Eigen::MatrixXd big(10, 10);
    big.setZero();
  } catch (const std::logic_error&) {
    guard_fired = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(threw);
  CHECK(guard_fired);
}

TEST_CASE("singular states never give NaN: zero velocity, zero metric, contact and penetration", "[core][fabric][singular]") {
  TwoDofFabric F;
  const auto geometry = pull(F.map, F.ee_term) + pull(IdentityMap<2>{}, F.q_term) + pull(F.barriers, F.barrier_term);
  const auto fabric = force(energize(geometry), F.q_potential);
  Workspace<2> ws;
  // zero velocity: the projector term is dropped, only the forcing acts
  fabric.evaluate(JointState<2>{Vec<2>(0.1, 0.1), Vec<2>::Zero()}, ws);
  CHECK(ws.alpha == 0.0);
  CHECK(ws.acceleration().allFinite());
  CHECK(rel_err(ws.f, F.q_potential.gradient(Vec<2>(0.1, 0.1))) < 1e-12);
  // a fabric made only of barriers moving away has zero metric: finite (zero) acceleration
  const auto only_barriers = energize(pull(F.barriers, F.barrier_term));
  Rng rng(31);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec<2> q = random_mat<2, 1>(rng, -3, 3), qd = random_mat<2, 1>(rng, -5, 5);  // includes x <= 0
    only_barriers.evaluate(JointState<2>{q, qd}, ws);
    CHECK(ws.acceleration().allFinite());
    fabric.evaluate(JointState<2>{q, qd}, ws);
    CHECK(ws.f.allFinite());
    CHECK(ws.acceleration().allFinite());
  }
}

TEST_CASE("damping matrix must be symmetric positive definite", "[core][errors]") {
  TwoDofFabric F;
  const auto fabric = energize(pull(IdentityMap<2>{}, F.q_term));
  Mat<2, 2> B;
  B << 1.0, 0.0, 0.0, -1.0;
  CHECK_THROWS_WITH(damp(fabric, B), Catch::Contains("positive definite"));
  CHECK_THROWS_AS(damp(fabric, 0.0), Error);
  CHECK_THROWS_AS(damp(fabric, std::nan("")), Error);
}
