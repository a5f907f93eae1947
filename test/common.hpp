// Shared helpers of the tests: seeded random data, finite differences, smooth nonlinear test maps.
#pragma once

#include <fabrics/core/core.hpp>

#include <Eigen/Cholesky>

#include <cmath>
#include <random>

namespace fabrics::test {

/// True in a build under AddressSanitizer (the sanitize preset: FABRICS_SANITIZE).
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

/// Size of a statistical test: \p full in a plain build, \p reduced under the sanitizers (about
/// 5–10x slower), so the sanitized suite fits in CI; the plain build keeps the full size. The
/// tests that use it (soaks, reach and limit sweeps) say what they assert at either size.
inline constexpr int sized(int full, int reduced) { return kSanitized ? reduced : full; }

/// The controller's rate in the tests: 60 Hz, as in the thesis [s].
inline constexpr double kDt = 1.0 / 60.0;

/// A seeded generator; every test draws from one of these.
using Rng = std::mt19937_64;

template <int R, int C = 1>
Mat<R, C> random_mat(Rng& rng, double lo = -1.0, double hi = 1.0) {
  std::uniform_real_distribution<double> u(lo, hi);
  Mat<R, C> m;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = u(rng);
  return m;
}

template <int D>
Mat<D, D> random_spd(Rng& rng, double min_eig = 0.5) {
  const Mat<D, D> A = random_mat<D, D>(rng);
  return A * A.transpose() + min_eig * Mat<D, D>::Identity();
}

inline double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }

/// Relative difference ‖a − b‖ / max(1, ‖a‖, ‖b‖).
template <class A, class B>
double rel_err(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  return (a - b).norm() / std::max({1.0, a.norm(), b.norm()});
}

/// Step for central differences: ∛ε scaled (truncation and round-off balanced).
inline constexpr double kFdStep = 1e-5;

/// A smooth nonlinear map φ: ℝᴺ → ℝᴰ with analytic J and J̇q̇:
/// xᵢ = Σⱼ Aᵢⱼ sin(qⱼ + cᵢⱼ) + bᵢ q_{i mod N} q_{(i+1) mod N}.
template <int D, int N>
struct SmoothMap {
  static constexpr int dim = D;
  Mat<D, N> A, c;
  Vec<D> b;
  Vec<D> offset = Vec<D>::Zero();

  explicit SmoothMap(Rng& rng) : A(random_mat<D, N>(rng)), c(random_mat<D, N>(rng, -3, 3)), b(random_mat<D, 1>(rng)) {}

  Vec<D> position(const Vec<N>& q) const {
    Vec<D> x = offset;
    for (int i = 0; i < D; ++i) {
      for (int j = 0; j < N; ++j) x[i] += A(i, j) * std::sin(q[j] + c(i, j));
      x[i] += b[i] * q[i % N] * q[(i + 1) % N];
    }
    return x;
  }
  Mat<D, N> jacobian(const Vec<N>& q) const {
    Mat<D, N> J;
    for (int i = 0; i < D; ++i)
      for (int j = 0; j < N; ++j) J(i, j) = A(i, j) * std::cos(q[j] + c(i, j));
    for (int i = 0; i < D; ++i) {
      const int a = i % N, bb = (i + 1) % N;
      J(i, a) += b[i] * q[bb];
      J(i, bb) += b[i] * q[a];
    }
    return J;
  }
  Vec<D> jdot_qdot(const Vec<N>& q, const Vec<N>& qd) const {
    Vec<D> v = Vec<D>::Zero();
    for (int i = 0; i < D; ++i) {
      for (int j = 0; j < N; ++j) v[i] -= A(i, j) * std::sin(q[j] + c(i, j)) * qd[j] * qd[j];
      const int a = i % N, bb = (i + 1) % N;
      v[i] += 2.0 * b[i] * qd[a] * qd[bb];
    }
    return v;
  }
  template <class Ctx>
  void evaluate(const Ctx& ctx, TaskState<D, N>& out) const {
    out.x = position(ctx.q);
    out.J = jacobian(ctx.q);
    out.xd = out.J * ctx.qd;
    out.Jdot_qdot = jdot_qdot(ctx.q, ctx.qd);
  }
};

/// A batch of scalar distance maps xₖ = aₖᵀ q + bₖ + ½ qᵀ Cₖ q (J̇q̇ = q̇ᵀCₖq̇), storage reserved up front.
template <int N>
struct QuadraticDistanceBatch : BatchMapTag {
  static constexpr int dim = 1;
  std::vector<Vec<N>> a;
  std::vector<double> b;
  std::vector<Mat<N, N>> C;
  QuadraticDistanceBatch(Rng& rng, int count) {
    a.reserve(count);
    b.reserve(count);
    C.reserve(count);
    for (int k = 0; k < count; ++k) {
      a.push_back(random_mat<N, 1>(rng));
      b.push_back(uniform(rng, 0.5, 1.5));
      const Mat<N, N> S = random_mat<N, N>(rng, -0.2, 0.2);
      C.push_back(S + S.transpose());
    }
  }
  int size() const { return static_cast<int>(a.size()); }
  template <class Ctx>
  void evaluate(const Ctx& ctx, int k, TaskState<1, N>& out) const {
    const Vec<N>& q = ctx.q;
    out.x[0] = a[k].dot(q) + b[k] + 0.5 * q.dot(C[k] * q);
    out.J = (a[k] + C[k] * q).transpose();
    out.xd = out.J * ctx.qd;
    out.Jdot_qdot[0] = ctx.qd.dot(C[k] * ctx.qd);
  }
};

/// One RK4 step of q̈ = accel(q, q̇).
template <int N, class F>
void rk4_step(Vec<N>& q, Vec<N>& qd, double dt, const F& accel) {
  const Vec<N> k1q = qd, k1v = accel(q, qd);
  const Vec<N> k2q = qd + 0.5 * dt * k1v, k2v = accel(q + 0.5 * dt * k1q, k2q);
  const Vec<N> k3q = qd + 0.5 * dt * k2v, k3v = accel(q + 0.5 * dt * k2q, k3q);
  const Vec<N> k4q = qd + dt * k3v, k4v = accel(q + dt * k3q, k4q);
  q += dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q);
  qd += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
}

}  // namespace fabrics::test
