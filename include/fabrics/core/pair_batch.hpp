/// \file
/// PairBatch<N>: a structure-of-arrays batch of scalar distance task states — distances x, rates
/// ẋ, curvature terms J̇q̇ in contiguous arrays and the Jacobian rows as one (pairs × N) matrix A —
/// and the barrier terms evaluated over the whole batch at once.
///
/// `pull(batch, Term<BarrierGeometry, BarrierEnergy>)` and `pull(batch, BarrierPotential)` are one
/// node each: the barrier scalars are array expressions over the batch (Eigen's vectorised exp and
/// log1p), and the pullback is the same algebra as the per-pair path done in one go,
///   Mₑ += Aᵀ W A,  fₑ += Aᵀ (fₑ,ᵢ + wᵢ J̇ᵢq̇),  g += Aᵀ (wᵢ (h₂,ᵢ + J̇ᵢq̇)),  ∂_qψ += Aᵀ ψ′,
/// with W = diag(wᵢ) the barrier metrics. Any other term or potential pulled through a PairBatch
/// takes the per-element path (each row as a TaskState<1, N>). Units: SI.
#pragma once

#include <fabrics/core/expressions.hpp>

#include <algorithm>

namespace fabrics {

/// Marker base of structure-of-arrays distance batches (PairBatch).
struct SoaBatchTag : BatchMapTag {};

/// A runtime-sized batch of scalar distance states, stored as arrays. Capacity is reserved up
/// front (reserve()); clear() and push() never allocate within it. Row k of J is ∂xₖ/∂q.
template <int N>
class PairBatch : public SoaBatchTag {
 public:
  /// Dimension of each element's task space.
  static constexpr int dim = 1;
  /// The Jacobian rows, column-major so each joint's column is contiguous over the pairs.
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, N>;

  /// Empty batch with room for \p capacity pairs.
  explicit PairBatch(int capacity = 0) { reserve(capacity); }

  /// Room for \p capacity pairs (keeps the current pairs if they fit; never shrinks).
  void reserve(int capacity) {
    if (capacity <= capacity_) return;
    capacity_ = capacity;
    const int n = size_;
    const Eigen::ArrayXd x0 = x_.head(n), xd0 = xd_.head(n), c0 = jdq_.head(n);
    const Rows J0 = J_.topRows(n);
    x_.resize(capacity);
    xd_.resize(capacity);
    jdq_.resize(capacity);
    J_.resize(capacity, N);
    for (auto* s : {&s0_, &s1_, &s2_, &s3_}) s->resize(capacity);
    W_.resize(capacity, N);
    x_.head(n) = x0;
    xd_.head(n) = xd0;
    jdq_.head(n) = c0;
    J_.topRows(n) = J0;
  }
  /// Removes every pair (keeps the capacity).
  void clear() { size_ = 0; }
  /// Appends a pair and returns its index; its Jacobian row is row(k) (to be filled by the caller).
  /// Past the capacity it grows (allocates): reserve enough outside the control loop.
  int push(double x, double xd, double jdot_qdot) {
    if (size_ == capacity_) reserve(std::max(16, 2 * capacity_));
    x_[size_] = x;
    xd_[size_] = xd;
    jdq_[size_] = jdot_qdot;
    return size_++;
  }

  /// Number of pairs.
  [[nodiscard]] int size() const { return size_; }
  /// Reserved room.
  [[nodiscard]] int capacity() const { return capacity_; }
  /// Distances (first size() entries valid).
  [[nodiscard]] auto x() const { return x_.head(size_); }
  /// Rates ẋ = J q̇.
  [[nodiscard]] auto xd() const { return xd_.head(size_); }
  /// Curvature terms J̇q̇.
  [[nodiscard]] auto jdot_qdot() const { return jdq_.head(size_); }
  /// The (size() × N) Jacobian rows.
  [[nodiscard]] auto J() const { return J_.topRows(size_); }
  /// Row k of the Jacobian, writable.
  [[nodiscard]] auto row(int k) { return J_.row(k); }
  /// Row k of the Jacobian.
  [[nodiscard]] auto row(int k) const { return J_.row(k); }
  /// Distance of pair k.
  [[nodiscard]] double x(int k) const { return x_[k]; }
  /// Rate of pair k.
  [[nodiscard]] double xd(int k) const { return xd_[k]; }
  /// J̇q̇ of pair k.
  [[nodiscard]] double jdot_qdot(int k) const { return jdq_[k]; }

  /// Element \p k as a TaskState (the per-element path of generic terms).
  template <class Ctx>
  void evaluate(const Ctx& /*ctx*/, int k, TaskState<1, N>& out) const {
    out.x[0] = x_[k];
    out.xd[0] = xd_[k];
    out.J = J_.row(k);
    out.Jdot_qdot[0] = jdq_[k];
  }

  /// Adds Aᵀ diag(w) A, Aᵀ a and Aᵀ b (w, a, b: arrays over the batch) into M, va and vb.
  /// The metric is accumulated as N(N+1)/2 column dot products (the columns are contiguous).
  template <class WArr, class AArr, class BArr>
  void pull_back(const WArr& w, const AArr& a, const BArr& b, Mat<N, N>& M, Vec<N>& va, Vec<N>& vb) const {
    const int n = size_;
    auto W = W_.topRows(n);
    W.noalias() = w.matrix().asDiagonal() * J_.topRows(n);
    for (int j = 0; j < N; ++j) {
      for (int k = 0; k <= j; ++k) {
        const double s = J_.col(j).head(n).dot(W.col(k));
        M(j, k) += s;
        if (k != j) M(k, j) += s;
      }
    }
    va.noalias() += J_.topRows(n).transpose() * a.matrix();
    vb.noalias() += J_.topRows(n).transpose() * b.matrix();
  }

  /// Scratch arrays of the batched evaluation (one term at a time uses them).
  struct Scratch {
    Eigen::ArrayXd &s0, &s1, &s2, &s3;
  };
  /// The scratch space (mutable: the batched nodes are const).
  [[nodiscard]] Scratch scratch() const { return Scratch{s0_, s1_, s2_, s3_}; }

 private:
  int size_ = 0, capacity_ = 0;
  Eigen::ArrayXd x_, xd_, jdq_;
  Rows J_;
  mutable Eigen::ArrayXd s0_, s1_, s2_, s3_;
  mutable Rows W_;
};

/// The barrier term of distance-space repulsion: geometry −ẋ²ψ′(x) with the directional energy.
using BarrierTerm = Term<BarrierGeometry, BarrierEnergy>;

namespace internal {
/// ψ′(x) of \p p over an array (no cutoff applied), in \p out; \p e gets exp(−|z|) of the ramp.
template <class XArr>
inline void barrier_derivative(const BarrierParams& p, const XArr& x, Eigen::ArrayXd& out, Eigen::ArrayXd& e) {
  const int n = static_cast<int>(x.size());
  auto xe = x.max(p.floor);
  out.head(n) = -p.barrier_gain * xe.square().inverse();
  if (p.relu_gain != 0.0) {
    auto z = -p.sharpness * (xe - p.offset);
    e.head(n) = (-z.abs()).exp();
    auto en = e.head(n);
    out.head(n) -= p.relu_gain * (z >= 0).select((1.0 + en).inverse(), en / (1.0 + en));
  }
}
}  // namespace internal

/// pull(batch, BarrierTerm): the barrier geometry and energy of every pair of a PairBatch, in one
/// node (see the file comment). Equal to the per-element path up to rounding.
template <class MapS, class TermS>
class PullBarrierBatchExpr : public GeometryExpr<PullBarrierBatchExpr<MapS, TermS>> {
 public:
  /// Stores the leaves (see the lifetime note of expressions.hpp).
  template <class A, class B>
  PullBarrierBatchExpr(A&& map, B&& term) : map_(std::forward<A>(map)), term_(std::forward<B>(term)) {}
  /// Adds every pair's barrier term to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& /*ctx*/, Workspace<N>& ws) const {
    const auto& b = map_;
    const int n = b.size();
    if (n == 0) return;
    const BarrierEnergy& E = term_.energy();
    const BarrierParams& P = term_.geometry().potential().params();
    auto s = b.scratch();
    const auto x = b.x(), xd = b.xd(), c = b.jdot_qdot();
    // energy: w = k(1/xₑ − 1/x_c) while approaching inside the cutoff, fₑ = −k ẋ²/(2xₑ²) above the floor
    auto xe = x.max(E.floor());
    auto inv = xe.inverse();
    auto on = (xd < 0.0) && (inv > E.inv_cutoff());
    auto w = s.s0.head(n);
    w = on.select(E.gain() * (inv - E.inv_cutoff()), 0.0);
    ws.L += 0.5 * (w * xd.square()).sum();
    // geometry h₂ = ẋ² ψ′(x) (ψ′ = 0 beyond the geometry's cutoff)
    internal::barrier_derivative(P, x, s.s1, s.s2);
    auto h = s.s1.head(n);
    h = (x < P.cutoff).select(xd.square() * h, 0.0);
    auto fe = s.s2.head(n);
    fe = (on && (x > E.floor())).select(-0.5 * E.gain() * xd.square() * inv.square(), 0.0) + w * c;
    auto g = s.s3.head(n);
    g = w * (h + c);
    b.pull_back(w, fe, g, ws.M, ws.f_e, ws.g);
  }

 private:
  MapS map_;
  TermS term_;
};

/// pull(batch, BarrierPotential): the forcing barrier of every pair of a PairBatch, in one node.
template <class MapS, class PotS>
class PullBarrierBatchPotentialExpr : public PotentialExpr<PullBarrierBatchPotentialExpr<MapS, PotS>> {
 public:
  /// Stores the leaves (see the lifetime note of expressions.hpp).
  template <class A, class B>
  PullBarrierBatchPotentialExpr(A&& map, B&& pot) : map_(std::forward<A>(map)), pot_(std::forward<B>(pot)) {}
  /// Adds every pair's ψ and ∂_qψ to \p ws.
  template <class Ctx, int N>
  void accumulate(const Ctx& /*ctx*/, Workspace<N>& ws) const {
    const auto& b = map_;
    const int n = b.size();
    if (n == 0) return;
    const BarrierParams& P = pot_.params();
    auto s = b.scratch();
    const auto x = b.x();
    auto xe = x.max(P.floor);
    auto d = s.s0.head(n);
    internal::barrier_derivative(P, x, s.s0, s.s1);
    auto psi = s.s2.head(n);
    psi = P.barrier_gain * xe.inverse();
    if (P.relu_gain != 0.0) {
      auto z = -P.sharpness * (xe - P.offset);
      psi += (P.relu_gain / P.sharpness) * (z.max(0.0) + s.s1.head(n).log1p());
    }
    psi += (x < P.floor).select(d * (x - P.floor), 0.0);  // tangent-line continuation below the floor
    auto in = x < P.cutoff;
    psi = in.select(psi - pot_.cutoff_value(), 0.0);
    d = in.select(d, 0.0);
    ws.psi += psi.sum();
    ws.dpsi.noalias() += b.J().transpose() * d.matrix();
  }

 private:
  MapS map_;
  PotS pot_;
};

namespace internal {
template <class Map>
struct batched_pull<Map, BarrierTerm, std::enable_if_t<std::is_base_of<SoaBatchTag, Map>::value>> : std::true_type {
  template <class MapS, class LeafS, class A, class B>
  static auto make(A&& map, B&& leaf) {
    return PullBarrierBatchExpr<MapS, LeafS>(std::forward<A>(map), std::forward<B>(leaf));
  }
};
template <class Map>
struct batched_pull<Map, BarrierPotential, std::enable_if_t<std::is_base_of<SoaBatchTag, Map>::value>> : std::true_type {
  template <class MapS, class LeafS, class A, class B>
  static auto make(A&& map, B&& leaf) {
    return PullBarrierBatchPotentialExpr<MapS, LeafS>(std::forward<A>(map), std::forward<B>(leaf));
  }
};
}  // namespace internal

}  // namespace fabrics
