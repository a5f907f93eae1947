// Spec algebra: the test maps themselves, pullback against finite differences along trajectories,
// combination, the energy projector and the commutation identities of thesis eq. 2.52–2.54.
#include "common.hpp"

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

TEST_CASE("test maps: analytic J and Jdot*qdot agree with central differences", "[core][map]") {
  Rng rng(1);
  SmoothMap<3, 2> map(rng);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec<2> q = random_mat<2, 1>(rng, -2, 2), qd = random_mat<2, 1>(rng, -2, 2);
    const Mat<3, 2> J = map.jacobian(q);
    for (int j = 0; j < 2; ++j) {  // one tangent direction at a time
      Vec<2> e = Vec<2>::Zero();
      e[j] = kFdStep;
      const Vec<3> col = (map.position(q + e) - map.position(q - e)) / (2 * kFdStep);
      CHECK(rel_err(col, J.col(j)) < 1e-8);
    }
    const Vec<3> jdqd_fd = (map.jacobian(q + kFdStep * qd) - map.jacobian(q - kFdStep * qd)) * qd / (2 * kFdStep);
    CHECK(rel_err(jdqd_fd, map.jdot_qdot(q, qd)) < 1e-8);
  }
}

namespace {
// A task-space spec (M, f(x, ẋ)) with constant SPD metric and a nonlinear force.
struct TaskSpec {
  Mat<3, 3> M;
  Mat<3, 3> K, C;
  Spec<3> at(const Vec<3>& x, const Vec<3>& xd) const {
    Vec<3> f = K * x + C * xd;
    f[0] += std::sin(x[1]) * xd.squaredNorm();
    return Spec<3>{M, f};
  }
};
}  // namespace

TEST_CASE("pullback: q trajectories of the pulled spec realise the task spec (finite differences of x)", "[core][pullback]") {
  Rng rng(2);
  SECTION("square map (D = N = 2): M ẍ + f = 0 along the path") {
    SmoothMap<2, 2> map(rng);
    const Mat<2, 2> M = random_spd<2>(rng);
    const Mat<2, 2> K = random_spd<2>(rng);
    auto task_f = [&](const Vec<2>& x, const Vec<2>& xd) -> Vec<2> {
      Vec<2> f = K * x;
      f[1] += std::cos(x[0]) * xd.squaredNorm();
      return f;
    };
    auto accel = [&](const Vec<2>& q, const Vec<2>& qd) -> Vec<2> {
      const Mat<2, 2> J = map.jacobian(q);
      const Vec<2> x = map.position(q), xd = J * qd;
      const Spec<2> pulled = pullback(Spec<2>{M, task_f(x, xd)}, J, map.jdot_qdot(q, qd));
      return pulled.acceleration();
    };
    Vec<2> q(0.3, -0.2), qd(0.1, 0.2);
    const double dt = 1e-3;
    std::vector<Vec<2>> qs{q}, qds{qd};
    for (int i = 0; i < 400; ++i) {
      rk4_step<2>(q, qd, dt, accel);
      qs.push_back(q);
      qds.push_back(qd);
    }
    double worst = 0;
    for (size_t i = 1; i + 1 < qs.size(); i += 20) {
      const Vec<2> xdd_fd = (map.position(qs[i + 1]) - 2 * map.position(qs[i]) + map.position(qs[i - 1])) / (dt * dt);
      const Vec<2> x = map.position(qs[i]), xd = map.jacobian(qs[i]) * qds[i];
      const Vec<2> residual = M * xdd_fd + task_f(x, xd);
      worst = std::max(worst, residual.norm() / std::max(1.0, task_f(x, xd).norm()));
    }
    CHECK(worst < 1e-5);
  }
  SECTION("tall map (D = 3 > N = 2): Jᵀ(M ẍ + f) = 0 along the path (least-squares realisation)") {
    SmoothMap<3, 2> map(rng);
    TaskSpec ts{random_spd<3>(rng), random_spd<3>(rng), random_mat<3, 3>(rng)};
    auto accel = [&](const Vec<2>& q, const Vec<2>& qd) -> Vec<2> {
      const Mat<3, 2> J = map.jacobian(q);
      return pullback(ts.at(map.position(q), J * qd), J, map.jdot_qdot(q, qd)).acceleration();
    };
    Vec<2> q(-0.4, 0.5), qd(0.3, -0.1);
    const double dt = 1e-3;
    std::vector<Vec<2>> qs{q}, qds{qd};
    for (int i = 0; i < 400; ++i) {
      rk4_step<2>(q, qd, dt, accel);
      qs.push_back(q);
      qds.push_back(qd);
    }
    double worst = 0, scale = 0;
    for (size_t i = 1; i + 1 < qs.size(); i += 20) {
      const Vec<3> xdd_fd = (map.position(qs[i + 1]) - 2 * map.position(qs[i]) + map.position(qs[i - 1])) / (dt * dt);
      const Mat<3, 2> J = map.jacobian(qs[i]);
      const Spec<3> s = ts.at(map.position(qs[i]), J * qds[i]);
      worst = std::max(worst, (J.transpose() * (s.M * xdd_fd + s.f)).norm());
      scale = std::max(scale, (J.transpose() * s.f).norm());
      // The FD acceleration also matches ẍ = J q̈ + J̇q̇ of the pulled solution.
      const Vec<2> qdd = accel(qs[i], qds[i]);
      CHECK(rel_err(xdd_fd, J * qdd + map.jdot_qdot(qs[i], qds[i])) < 1e-5);
    }
    REQUIRE(scale > 0.1);  // the check is not vacuous
    CHECK(worst / scale < 1e-5);
  }
}

TEST_CASE("pullback: dropping or flipping the curvature term J̇q̇ breaks the realisation", "[core][pullback]") {
  // Guards the sign convention ẍ = Jq̈ + J̇q̇ (tud-amr/fabrics subtracts it).
  Rng rng(3);
  SmoothMap<2, 2> map(rng);
  const Mat<2, 2> M = Mat<2, 2>::Identity();
  const Vec<2> q(0.2, 0.4), qd(1.5, -1.0);
  const Mat<2, 2> J = map.jacobian(q);
  const Vec<2> f(0.3, -0.2);
  const Vec<2> right = pullback(Spec<2>{M, f}, J, map.jdot_qdot(q, qd)).acceleration();
  const Vec<2> wrong = pullback(Spec<2>{M, f}, J, -map.jdot_qdot(q, qd)).acceleration();
  CHECK(rel_err(J * right + map.jdot_qdot(q, qd), -f) < 1e-12);
  CHECK(rel_err(J * wrong + map.jdot_qdot(q, qd), -f) > 1e-3);
}

TEST_CASE("combination: canonical acceleration is the metric-weighted average", "[core][combination]") {
  Rng rng(4);
  for (int trial = 0; trial < 50; ++trial) {
    const Spec<4> a{random_spd<4>(rng), random_mat<4, 1>(rng)};
    const Spec<4> b{random_spd<4>(rng), random_mat<4, 1>(rng)};
    const Spec<4> c{random_spd<4>(rng), random_mat<4, 1>(rng)};
    const Vec<4> avg = (a.M + b.M + c.M).inverse() * (a.M * a.acceleration() + b.M * b.acceleration() + c.M * c.acceleration());
    CHECK(rel_err((a + b + c).acceleration(), avg) < 1e-12);
    // natural <-> canonical round trip
    CHECK(rel_err(natural(canonical(a)).f, a.f) < 1e-12);
  }
  // A singular metric gives the least-norm solution, never NaN.
  Spec<2> s{Mat<2, 2>::Zero(), Vec<2>(1.0, 2.0)};
  s.M(0, 0) = 2.0;
  const Vec<2> a = s.acceleration();
  CHECK(a.allFinite());
  CHECK(a[0] == Approx(-0.5));
  CHECK(a[1] == 0.0);
}

TEST_CASE("energy projector: ẋᵀ Pₑ v = 0", "[core][energize]") {
  Rng rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const Mat<7, 7> M = random_spd<7>(rng, 0.01);
    const Vec<7> xd = random_mat<7, 1>(rng), v = random_mat<7, 1>(rng, -100, 100);
    const Vec<7> pv = energy_projector<7>(M, xd, v);
    CHECK(std::abs(xd.dot(pv)) <= 1e-12 * xd.norm() * v.norm());
    // The energized force differs from fₑ only by a zero-work term.
    const Spec<7> g{M, random_mat<7, 1>(rng)}, e{M, random_mat<7, 1>(rng)};
    const Spec<7> en = energize(g, e, xd);
    CHECK(std::abs(xd.dot(en.f - e.f)) <= 1e-12 * xd.norm() * std::max(en.f.norm(), e.f.norm()));
  }
  // Below the kinetic threshold the projector term is 0, never NaN.
  const Mat<3, 3> M = Mat<3, 3>::Identity();
  const Vec<3> tiny = Vec<3>::Constant(1e-9);
  CHECK(energy_projector<3>(M, tiny, Vec<3>::Ones()).isZero(0));
  CHECK(energy_projector<3>(M, Vec<3>::Zero(), Vec<3>::Ones()).isZero(0));
  const Spec<3> en = energize(Spec<3>{M, Vec<3>::Ones()}, Spec<3>{M, Vec<3>::Zero()}, Vec<3>::Zero().eval());
  CHECK(en.f.allFinite());
}

TEST_CASE("energize ∘ pull = pull ∘ energize (thesis eq. 2.52)", "[core][energize]") {
  Rng rng(6);
  for (int trial = 0; trial < 100; ++trial) {
    const Mat<4, 3> J = random_mat<4, 3>(rng);
    const Vec<4> jdqd = random_mat<4, 1>(rng);
    const Vec<3> qd = random_mat<3, 1>(rng);
    const Vec<4> xd = J * qd;
    const Mat<4, 4> Me = random_spd<4>(rng);
    const Vec<4> fe = random_mat<4, 1>(rng), h2 = random_mat<4, 1>(rng);
    const Spec<4> energy{Me, fe}, geometry{Me, Me * h2};
    const Spec<3> a = pullback(energize(geometry, energy, xd), J, jdqd);
    const Spec<3> b = energize(pullback(geometry, J, jdqd), pullback(energy, J, jdqd), qd);
    CHECK(rel_err(a.M, b.M) < 1e-12);
    CHECK(rel_err(a.f, b.f) < 1e-12);
  }
}

TEST_CASE("energize then combine = combine then energize (thesis eq. 2.53–2.54)", "[core][energize]") {
  Rng rng(7);
  SECTION("exact when the energies' metrics are proportional (e.g. isotropic energies in one space)") {
    for (int trial = 0; trial < 100; ++trial) {
      const Mat<3, 3> M0 = random_spd<3>(rng);
      const Vec<3> xd = random_mat<3, 1>(rng);
      Spec<3> sum_g = Spec<3>::Zero(), sum_e = Spec<3>::Zero(), sum_energized = Spec<3>::Zero();
      for (int i = 0; i < 3; ++i) {
        const Mat<3, 3> Mi = uniform(rng, 0.1, 5.0) * M0;
        const Spec<3> e{Mi, random_mat<3, 1>(rng)}, g{Mi, Mi * random_mat<3, 1>(rng)};
        sum_g += g;
        sum_e += e;
        sum_energized += energize(g, e, xd);
      }
      const Spec<3> once = energize(sum_g, sum_e, xd);
      CHECK(rel_err(once.M, sum_energized.M) < 1e-12);
      CHECK(rel_err(once.f, sum_energized.f) < 1e-12);
    }
  }
  SECTION("in general both conserve the same total energy but are different fabrics") {
    // Thesis eq. 2.53 is stated without this condition; numerically it does not hold for
    // unrelated metrics. Both forms add only zero-work terms to Σfₑ, so both conserve ΣLₑ.
    const Vec<3> xd = random_mat<3, 1>(rng);
    Spec<3> sum_g = Spec<3>::Zero(), sum_e = Spec<3>::Zero(), sum_energized = Spec<3>::Zero();
    for (int i = 0; i < 3; ++i) {
      const Mat<3, 3> Mi = random_spd<3>(rng);
      const Spec<3> e{Mi, random_mat<3, 1>(rng)}, g{Mi, Mi * random_mat<3, 1>(rng)};
      sum_g += g;
      sum_e += e;
      sum_energized += energize(g, e, xd);
    }
    const Spec<3> once = energize(sum_g, sum_e, xd);
    CHECK(std::abs(xd.dot(once.f - sum_e.f)) < 1e-12 * once.f.norm());
    CHECK(std::abs(xd.dot(sum_energized.f - sum_e.f)) < 1e-12 * sum_energized.f.norm());
    CHECK(rel_err(once.f, sum_energized.f) > 1e-6);
  }
}
