// Dynamics identities: M SPD, rnea∘aba = id, columns of crba, Ṁ − 2C skew with C from the
// Christoffel symbols of crba matching rnea's Coriolis term, passive energy conservation; no allocation.
#include "robot_common.hpp"

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {

template <int N>
void check_dynamics_identities(const RobotModel<N>& model, Rng& rng) {
  DynamicsData<N> d(model);
  for (int trial = 0; trial < 10; ++trial) {
    const Vec<N> q = random_mat<N, 1>(rng, -2, 2), qd = random_mat<N, 1>(rng, -2, 2);
    const Vec<N> tau = random_mat<N, 1>(rng, -20, 20);
    const Mat<N, N> M = crba(model, d, q);
    CHECK(rel_err(M, M.transpose()) < 1e-14);
    CHECK(Eigen::SelfAdjointEigenSolver<Mat<N, N>>(M).eigenvalues().minCoeff() > 0);
    // rnea(q, q̇, aba(q, q̇, τ)) = τ
    const Vec<N> qdd = aba(model, d, q, qd, tau);
    CHECK(rel_err(rnea(model, d, q, qd, qdd), tau) < 1e-10);
    // columns of crba = rnea(q, 0, eⱼ) − g(q)
    const Vec<N> g = gravity_torques(model, d, q);
    for (int j = 0; j < N; ++j) {
      Vec<N> e = Vec<N>::Zero();
      e[j] = 1.0;
      const Vec<N> col = rnea(model, d, q, Vec<N>::Zero(), e) - g;
      CHECK(rel_err(col, M.col(j)) < 1e-12);
    }
    // Christoffel C from ∂M/∂q (central differences of crba).
    std::array<Mat<N, N>, N> dM;
    for (int k = 0; k < N; ++k) {
      Vec<N> e = Vec<N>::Zero();
      e[k] = kFdStep;
      const Mat<N, N> Mp = crba(model, d, Vec<N>(q + e));  // copy: crba returns a reference into d
      const Mat<N, N> Mm = crba(model, d, Vec<N>(q - e));
      dM[k] = (Mp - Mm) / (2 * kFdStep);
    }
    Mat<N, N> C = Mat<N, N>::Zero(), Mdot = Mat<N, N>::Zero();
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        for (int k = 0; k < N; ++k) C(i, j) += 0.5 * (dM[k](i, j) + dM[j](i, k) - dM[i](j, k)) * qd[k];
    for (int k = 0; k < N; ++k) Mdot += dM[k] * qd[k];
    const Vec<N> Cqd = coriolis_torques(model, d, q, qd);
    CHECK(rel_err(C * qd, Cqd) < 1e-7);  // RNEA's Coriolis term matches CRBA's metric
    const Mat<N, N> S = Mdot - 2 * C;
    CHECK(rel_err(S, Mat<N, N>(-S.transpose())) < 1e-7);
    // ABA equals M⁻¹(τ − Cq̇ − g)
    CHECK(rel_err(qdd, M.ldlt().solve(tau - Cqd - g)) < 1e-9);
  }
}

template <int N>
void check_passive_energy(RobotModel<N> model, Rng& rng) {
  model.gravity.setZero();
  DynamicsData<N> d(model);
  Vec<N> q = random_mat<N, 1>(rng, -1, 1), qd = random_mat<N, 1>(rng, -1, 1);
  auto energy = [&](const Vec<N>& qq, const Vec<N>& vv) { return 0.5 * vv.dot(crba(model, d, qq) * vv); };
  const double E0 = energy(q, qd);
  auto accel = [&](const Vec<N>& qq, const Vec<N>& vv) -> Vec<N> { return aba(model, d, qq, vv, Vec<N>::Zero()); };
  double worst = 0;
  for (int i = 0; i < 2000; ++i) {
    rk4_step<N>(q, qd, 5e-4, accel);
    worst = std::max(worst, std::abs(energy(q, qd) - E0) / E0);
  }
  CHECK(worst < 1e-6);
}

}  // namespace

TEST_CASE("dynamics identities on random chains", "[robot][dynamics]") {
  Rng rng(201);
  for (int k = 0; k < 3; ++k) {
    check_dynamics_identities<7>(random_chain<7>(rng), rng);
    check_dynamics_identities<6>(random_chain<6>(rng, false), rng);
  }
}

TEST_CASE("passive motion without gravity conserves kinetic energy (RK4)", "[robot][dynamics]") {
  Rng rng(202);
  check_passive_energy<7>(random_chain<7>(rng), rng);
  check_passive_energy<6>(random_chain<6>(rng, false), rng);
}

TEST_CASE("dynamics algorithms do not allocate", "[robot][dynamics][alloc]") {
  Rng rng(203);
  const RobotModel<7> m = random_chain<7>(rng);
  DynamicsData<7> d(m);
  const Vec<7> q = random_mat<7, 1>(rng), qd = random_mat<7, 1>(rng), tau = random_mat<7, 1>(rng);
  Eigen::internal::set_is_malloc_allowed(false);
  bool bad = false;
  try {
    bad |= !rnea(m, d, q, qd, tau).allFinite();
    bad |= !crba(m, d, q).allFinite();
    bad |= !aba(m, d, q, qd, tau).allFinite();
    bad |= !coriolis_torques(m, d, q, qd).allFinite();
  } catch (...) {
    bad = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK_FALSE(bad);
}
