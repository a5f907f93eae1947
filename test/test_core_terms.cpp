// Energies, potentials and geometries: every analytic derivative against central differences,
// homogeneity, singular states and bad parameters.
#include "common.hpp"

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {

/// ∂L/∂ẋ by central differences (exact up to round-off for energies quadratic in ẋ, so a large step).
template <int D, class E>
Vec<D> momentum_fd(const E& e, const Vec<D>& x, const Vec<D>& xd, double h = 1e-3) {
  Vec<D> p;
  for (int i = 0; i < D; ++i) {
    Vec<D> d = Vec<D>::Zero();
    d[i] = h;
    p[i] = (e.lagrangian(x, xd + d) - e.lagrangian(x, xd - d)) / (2 * h);
  }
  return p;
}

/// Checks Mₑ = ∂²L/∂ẋ² and fₑ = (∂²L/∂ẋ∂x)ẋ − ∂L/∂x against finite differences of L alone.
template <int D, class E>
void check_energy_derivatives(const E& e, const Vec<D>& x, const Vec<D>& xd) {
  const double h = 1e-3, hx = 1e-5;  // velocity step (L is quadratic in ẋ), position step
  const EnergyEval<D> ev = e.eval(x, xd);
  Mat<D, D> M_fd;
  Vec<D> dL_dx;
  for (int j = 0; j < D; ++j) {
    Vec<D> d = Vec<D>::Zero();
    d[j] = h;
    M_fd.col(j) = (momentum_fd<D>(e, x, xd + d) - momentum_fd<D>(e, x, xd - d)) / (2 * h);
    Vec<D> dx = Vec<D>::Zero();
    dx[j] = hx;
    dL_dx[j] = (e.lagrangian(x + dx, xd) - e.lagrangian(x - dx, xd)) / (2 * hx);
  }
  const Vec<D> mixed = (momentum_fd<D>(e, x + hx * xd, xd) - momentum_fd<D>(e, x - hx * xd, xd)) / (2 * hx);
  const Vec<D> f_fd = mixed - dL_dx;
  CHECK(rel_err(ev.M, M_fd) < 1e-6);
  CHECK(rel_err(ev.f, f_fd) < 1e-6);
  // Homogeneity of degree 2: L(x, λẋ) = λ² L(x, ẋ), fₑ likewise.
  CHECK(e.lagrangian(x, 3.0 * xd) == Approx(9.0 * ev.L).epsilon(1e-12));
  CHECK(rel_err(e.eval(x, 3.0 * xd).f, 9.0 * ev.f) < 1e-12);
}

template <int D, class P>
void check_potential_gradient(const P& p, const Vec<D>& x, double tol = 1e-8) {
  Vec<D> g_fd;
  for (int j = 0; j < D; ++j) {
    Vec<D> d = Vec<D>::Zero();
    d[j] = kFdStep;
    g_fd[j] = (p.value(x + d) - p.value(x - d)) / (2 * kFdStep);
  }
  CHECK(rel_err(p.gradient(x), g_fd) < tol);
}

}  // namespace

TEST_CASE("energies: metric and force equal the derivatives of the Lagrangian", "[core][energy]") {
  Rng rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<3> x = random_mat<3, 1>(rng), xd = random_mat<3, 1>(rng, -2, 2);
    check_energy_derivatives<3>(IsotropicEnergy<3>(uniform(rng, 0.1, 3.0)), x, xd);
    TanhMassParams p;
    p.mass_far = uniform(rng, 0.1, 1.0);
    p.mass_near = uniform(rng, 1.0, 20.0);
    p.sharpness = uniform(rng, 1.0, 10.0);
    p.offset = uniform(rng, 0.0, 0.3);
    const TanhMassEnergy<3> tanh_energy(p, random_mat<3, 1>(rng, -0.5, 0.5));
    check_energy_derivatives<3>(tanh_energy, x, xd);
    // approaching barrier (ẋ < 0) at a positive distance
    const BarrierEnergy barrier(uniform(rng, 0.1, 2.0));
    check_energy_derivatives<1>(barrier, Vec<1>(uniform(rng, 0.05, 1.0)), Vec<1>(-uniform(rng, 0.1, 2.0)));
  }
}

TEST_CASE("tanh mass energy: mass rises from m_far to exactly m_near at the target", "[core][energy]") {
  TanhMassParams p;
  p.mass_far = 0.5;
  p.mass_near = 10.0;
  p.sharpness = 8.0;
  p.offset = 0.1;
  const TanhMassEnergy<3> e(p, Vec<3>(0.1, 0.2, 0.3));
  const Vec<3> v(1, 0, 0);
  CHECK(e.eval(Vec<3>(0.1, 0.2, 0.3), v).M(0, 0) == Approx(10.0).epsilon(1e-3));  // smoothing ε = 1 mm
  CHECK(e.eval(Vec<3>(5.0, 0.2, 0.3), v).M(0, 0) == Approx(0.5).epsilon(1e-6));
  double last = 1e9;
  for (double d = 0; d < 2.0; d += 0.05) {  // monotone
    const double m = e.eval(Vec<3>(0.1 + d, 0.2, 0.3), v).M(0, 0);
    CHECK(m <= last + 1e-12);
    last = m;
  }
  // At the target itself everything is finite.
  const EnergyEval<3> at = e.eval(Vec<3>(0.1, 0.2, 0.3), v);
  CHECK(at.f.allFinite());
}

TEST_CASE("barrier energy: switches off moving away and stays finite at and below contact", "[core][energy][singular]") {
  const BarrierEnergy e(1.5, 1e-3);
  const EnergyEval<1> away = e.eval(Vec<1>(0.2), Vec<1>(0.3));
  CHECK(away.M(0, 0) == 0.0);
  CHECK(away.f[0] == 0.0);
  CHECK(away.L == 0.0);
  const EnergyEval<1> toward = e.eval(Vec<1>(0.2), Vec<1>(-0.3));
  CHECK(toward.M(0, 0) == Approx(1.5 / 0.2));
  for (double x : {1e-3, 1e-6, 0.0, -1e-3, -1.0}) {
    const EnergyEval<1> ev = e.eval(Vec<1>(x), Vec<1>(-0.3));
    CHECK(std::isfinite(ev.L));
    CHECK(std::isfinite(ev.M(0, 0)));
    CHECK(std::isfinite(ev.f[0]));
    CHECK(ev.M(0, 0) == Approx(1.5 / 1e-3));
  }
  CHECK(e.eval(Vec<1>(0.3), Vec<1>(0.0)).M(0, 0) == 0.0);
}

TEST_CASE("barrier cutoffs: energy and potential fall continuously to 0 at the cutoff", "[core][energy][potential]") {
  const BarrierEnergy e(1.5, 1e-3, 0.4);
  CHECK(e.eval(Vec<1>(0.4 - 1e-9), Vec<1>(-1.0)).L == Approx(0.0).margin(1e-7));
  CHECK(e.eval(Vec<1>(0.5), Vec<1>(-1.0)).L == 0.0);
  check_energy_derivatives<1>(e, Vec<1>(0.2), Vec<1>(-0.7));  // derivatives unchanged below the cutoff
  BarrierParams bp{0.5, 20.0, 20.0, 0.1, 1e-3};
  bp.cutoff = 0.3;
  const BarrierPotential b(bp);
  CHECK(b.value(Vec<1>(0.3 - 1e-9)) == Approx(0.0).margin(1e-6));
  CHECK(b.value(Vec<1>(0.35)) == 0.0);
  CHECK(b.gradient(Vec<1>(0.35))[0] == 0.0);
  check_potential_gradient<1>(b, Vec<1>(0.15), 1e-6);
}

TEST_CASE("potentials: gradients agree with central differences", "[core][potential]") {
  Rng rng(12);
  for (int trial = 0; trial < 30; ++trial) {
    const LogCoshPotential<3> p(uniform(rng, 0.1, 10), uniform(rng, 0.5, 20), random_mat<3, 1>(rng));
    check_potential_gradient<3>(p, random_mat<3, 1>(rng, -2, 2), 1e-7);
    BarrierParams bp;
    bp.barrier_gain = uniform(rng, 0.0, 10.0);
    bp.relu_gain = uniform(rng, 0.0, 100.0);
    bp.sharpness = uniform(rng, 1.0, 20.0);
    bp.offset = uniform(rng, 0.0, 0.5);
    const BarrierPotential b(bp);
    check_potential_gradient<1>(b, Vec<1>(uniform(rng, 0.05, 1.5)), 1e-6);
    check_potential_gradient<1>(b, Vec<1>(uniform(rng, -1.0, 0.0)), 1e-6);  // tangent continuation
  }
}

TEST_CASE("log-cosh potential: smooth at the target, gradient bounded by k·alpha", "[core][potential][singular]") {
  const LogCoshPotential<3> p(2.0, 5.0, Vec<3>(1, 2, 3));
  CHECK(p.value(Vec<3>(1, 2, 3)) == 0.0);
  CHECK(p.gradient(Vec<3>(1, 2, 3)).isZero(0));
  check_potential_gradient<3>(p, Vec<3>(1 + 1e-7, 2, 3), 1e-6);
  CHECK(p.gradient(Vec<3>(1e6, 0, 0)).norm() <= 10.0 + 1e-12);
  CHECK(std::isfinite(p.value(Vec<3>(1e6, 0, 0))));  // no overflow of cosh
  // Quadratic near the target: ψ ≈ ½kα²d².
  CHECK(p.value(Vec<3>(1.001, 2, 3)) == Approx(0.5 * 2 * 25 * 1e-6).epsilon(1e-4));
}

TEST_CASE("barrier potential: finite and C1 through the floor, decreasing in x", "[core][potential][singular]") {
  BarrierParams bp;
  bp.barrier_gain = 1.0;
  bp.relu_gain = 10.0;
  bp.floor = 1e-3;
  const BarrierPotential b(bp);
  double psi_lo, d_lo, psi_hi, d_hi;
  b.scalar(bp.floor - 1e-12, psi_lo, d_lo);
  b.scalar(bp.floor + 1e-12, psi_hi, d_hi);
  CHECK(std::abs(psi_lo - psi_hi) <= 2.5e-12 * std::abs(d_hi) + 1e-10);  // only the slope over 2e-12
  CHECK(d_lo == Approx(d_hi).epsilon(1e-6));
  double last = std::numeric_limits<double>::infinity();
  for (double x = -0.5; x < 2.0; x += 0.01) {
    double psi, d;
    b.scalar(x, psi, d);
    CHECK(std::isfinite(psi));
    CHECK(d < 0);  // always pushes outward
    CHECK(psi < last);
    last = psi;
  }
}

TEST_CASE("geometries are homogeneous of degree 2 in velocity", "[core][geometry]") {
  Rng rng(13);
  const AttractorGeometry<3> attractor(LogCoshPotential<3>(3.0, 4.0, random_mat<3, 1>(rng)));
  const BarrierGeometry barrier{BarrierPotential(BarrierParams{2.0, 50.0, 20.0, 0.2, 1e-3})};
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<3> x = random_mat<3, 1>(rng), xd = random_mat<3, 1>(rng);
    const double lambda = uniform(rng, 0.1, 10.0);
    CHECK(rel_err(attractor.h2(x, lambda * xd), lambda * lambda * attractor.h2(x, xd)) < 1e-12);
    const Vec<1> s(uniform(rng, 0.01, 1.0)), sd(uniform(rng, -1, 1));
    CHECK(rel_err(barrier.h2(s, lambda * sd), lambda * lambda * barrier.h2(s, sd)) < 1e-12);
    // The attractor accelerates toward its target: −h₂ points down the gradient.
    CHECK(attractor.acceleration(x, xd).dot(attractor.potential().gradient(x)) <= 0);
  }
}

TEST_CASE("bad parameters are refused with fabrics::Error naming the parameter", "[core][errors]") {
  CHECK_THROWS_WITH(LogCoshPotential<3>(-1.0, 1.0), Catch::Contains("gain"));
  CHECK_THROWS_WITH(LogCoshPotential<3>(1.0, std::nan("")), Catch::Contains("sharpness"));
  CHECK_THROWS_AS(IsotropicEnergy<2>(0.0), Error);
  CHECK_THROWS_WITH(BarrierEnergy(1.0, 0.0), Catch::Contains("floor"));
  CHECK_THROWS_WITH(BarrierPotential(BarrierParams{-1.0}), Catch::Contains("barrier_gain"));
  TanhMassParams p;
  p.mass_near = -2.0;
  CHECK_THROWS_WITH(TanhMassEnergy<3>(p), Catch::Contains("mass"));
  p = TanhMassParams{};
  p.smoothing = 0.0;
  CHECK_THROWS_WITH(TanhMassEnergy<3>(p), Catch::Contains("smoothing"));
}
