/// \file
/// PairBatch<N>: a structure-of-arrays batch of scalar distance task states — distances x, rates
/// ẋ, curvature terms J̇q̇ in contiguous arrays and the Jacobian rows as one (pairs × N) matrix A,
/// stored row-major with each row padded to whole packets (PairBatch::padded lanes, the extra ones
/// 0), so a component writes a pair's row and the pullbacks read it as packets — and the barrier
/// terms evaluated over the whole batch at once.
///
/// `pull(batch, Term<BarrierGeometry, BarrierEnergy>)` and `pull(batch, BarrierPotential)` are one
/// node each: the barrier scalars are kernels over the whole batch (core/kernels/batch_kernels.inc,
/// compiled per instruction set and dispatched to the CPU's widest: core/simd.hpp), and the pullback
/// is the same algebra as the per-pair path done in one go,
///   Mₑ += Aᵀ W A,  fₑ += Aᵀ (fₑ,ᵢ + wᵢ J̇ᵢq̇),  g += Aᵀ (wᵢ (h₂,ᵢ + J̇ᵢq̇)),  ∂_qψ += Aᵀ ψ′,
/// with W = diag(wᵢ) the barrier metrics. Any other term or potential pulled through a PairBatch
/// takes the per-element path (each row as a TaskState<1, N>). Units: SI.
#pragma once

#include <fabrics/core/expressions.hpp>
#include <fabrics/core/simd.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <type_traits>

// The batch kernels (internal::simd_<set>::barrier_term_scalars, pull_rows, …), once per instruction set.
#define FABRICS_SIMD_KERNELS <fabrics/core/kernels/batch_kernels.inc>
#include <fabrics/core/simd_foreach.hpp>

namespace fabrics {

/// Marker base of structure-of-arrays distance batches (PairBatch).
struct SoaBatchTag : BatchMapTag {};

/// How a pair's distance x in a batch relates to its geometric distance d where a map x = f(d)
/// relieves it (ObstacleRepulsion's goal approach; none for most pairs): locally x = slope·d +
/// offset, ẋ = slope·ḋ, J = slope·∂d/∂q and J̇q̇ = slope·(∂d/∂q)˙q̇ + bend with bend = f″(d)ḋ²; the
/// clearance guard keeps d ≥ min(its margin, keep).
struct PairRelief {
  double offset = 0.0;  ///< x − slope·d (m)
  double slope = 1.0;   ///< f′(d) (> 0)
  double bend = 0.0;    ///< f″(d)·ḋ² (m/s²)
  double keep = std::numeric_limits<double>::infinity();  ///< geometric clearance the guard may let the pair come down to (m)
};

/// Reliefs as a structure of arrays (a component's by-sphere columns): entry i of each array is
/// that field of candidate i's PairRelief (none: offset 0, slope 1, bend 0, keep +∞).
struct ReliefArrays {
  const double* offset;  ///< PairRelief::offset by candidate
  const double* slope;   ///< PairRelief::slope by candidate
  const double* bend;    ///< PairRelief::bend by candidate
  const double* keep;    ///< PairRelief::keep by candidate
};

/// A runtime-sized batch of scalar distance states, stored as arrays. Capacity is reserved up
/// front (reserve()); clear() and push() never allocate within it. Row k of J is ∂xₖ/∂q.
template <int N>
class PairBatch : public SoaBatchTag {
 public:
  /// Dimension of each element's task space.
  static constexpr int dim = 1;
  /// The distances, rates, J̇q̇, reliefs and scratch arrays have room (finite entries) up to the capacity
  /// rounded up to a multiple of kPairSlots, so the batched kernels run whole packets on every
  /// instruction set (1, 2, 4 or 8 doubles); the same on every ISA (no ISA-dependent constant).
  static constexpr int kPairSlots = 8;
  /// Lanes of a stored row: N rounded up to a multiple of 4, so that a row is whole packets on
  /// every instruction set (SSE2: 2 lanes, AVX: 4, AVX-512: 8). Lanes N… of a row hold 0.
  static constexpr int padded = kPaddedLanes<N>;
  /// The stored Jacobian rows: row-major, padded, so a pair's row is one contiguous run of packets
  /// (written and read whole). J(), row() and rows() show their first N columns.
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, padded, Eigen::RowMajor>;
  /// One stored row (padded).
  using PaddedRow = Eigen::Matrix<double, 1, padded>;

  /// Empty batch with room for \p capacity pairs.
  explicit PairBatch(int capacity = 0) { reserve(capacity); }

  /// Room for \p capacity pairs (keeps the current pairs if they fit; never shrinks).
  void reserve(int capacity) {
    if (capacity <= capacity_) return;
    capacity_ = capacity;
    const int n = size_;
    const Eigen::ArrayXd x0 = x_.head(n), xd0 = xd_.head(n), c0 = jdq_.head(n), o0 = offset_.head(n), l0 = slope_.head(n),
                         b0 = bend_.head(n), k0 = keep_.head(n);
    const Rows J0 = J_.topRows(n);
    // the kernels' arrays run to whole kPairSlots (their last packet reads and writes past size()),
    // finite where no pair was stored yet
    const int slots = (capacity + kPairSlots - 1) / kPairSlots * kPairSlots;
    x_.setZero(slots);
    xd_.setZero(slots);
    jdq_.setZero(slots);
    offset_.setZero(slots);
    slope_.setOnes(slots);
    bend_.setZero(slots);
    keep_.setConstant(slots, std::numeric_limits<double>::infinity());
    J_.setZero(capacity, padded);  // the padding lanes stay 0
    for (auto* s : {&s0_, &s1_, &s2_, &s3_}) s->setZero(slots);
    x_.head(n) = x0;
    xd_.head(n) = xd0;
    jdq_.head(n) = c0;
    offset_.head(n) = o0;  // the entries beyond the pairs hold none again: the defaults above
    slope_.head(n) = l0;
    bend_.head(n) = b0;
    keep_.head(n) = k0;
    J_.topRows(n) = J0;
    stale_end_ = 0;
  }
  /// Removes every pair (keeps the capacity). The reliefs stored stay until a push without one
  /// overwrites them with none (a batch that never had one writes no relief at all).
  void clear() {
    size_ = approach_end_ = 0;
    stale_end_ = std::max(stale_end_, relief_end_);
    relief_end_ = 0;
  }
  /// Appends a pair and returns its index; its Jacobian row is row(k) (to be filled by the caller).
  /// \p relief says how x relates to the geometric distance (PairRelief; none by default).
  /// Past the capacity it grows (allocates): reserve enough outside the control loop.
  int push(double x, double xd, double jdot_qdot, const PairRelief& relief = {}) {
    if (size_ == capacity_) reserve(std::max(16, 2 * capacity_));
    x_[size_] = x;
    xd_[size_] = xd;
    jdq_[size_] = jdot_qdot;
    const bool none = relief.offset == 0.0 && relief.slope == 1.0 && relief.bend == 0.0 && relief.keep == std::numeric_limits<double>::infinity();
    if (!none || size_ < stale_end_) {
      offset_[size_] = relief.offset;
      slope_[size_] = relief.slope;
      bend_[size_] = relief.bend;
      keep_[size_] = relief.keep;
    }  // else none, which the entry holds already
    if (!none) relief_end_ = size_ + 1;
    if (xd < 0) approach_end_ = size_ + 1;
    if (size_ + 1 >= stale_end_) stale_end_ = 0;
    return size_++;  // the row's padding lanes hold 0 already (every writer keeps them 0)
  }
  /// Appends \p m pairs at once: pair k's distance, rate and J̇q̇ are x[idx[k]], xd[idx[k]] and
  /// jdq[idx[k]], its relief relief[idx[k]] (none where \p relief is null); their Jacobian rows are
  /// rows(begin, m), to be filled by the caller (their padding lanes hold 0 already: every writer
  /// keeps them 0). Returns begin, the index of the first. Past the capacity it grows (allocates).
  int push_gathered(int m, const int* idx, const double* x, const double* xd, const double* jdq, const PairRelief* relief = nullptr) {
    return push_gathered(m, idx, x, xd, jdq, relief, [&](int k, double* po, double* pl, double* pb, double* pk) {
      const PairRelief& r = relief[idx[k]];
      po[k] = r.offset;
      pl[k] = r.slope;
      pb[k] = r.bend;
      pk[k] = r.keep;
    });
  }
  /// The same with the reliefs as arrays (\p relief may be null: none): pair k's relief is entry
  /// idx[k] of each of \p relief's arrays.
  int push_gathered(int m, const int* idx, const double* x, const double* xd, const double* jdq, const ReliefArrays* relief) {
    return push_gathered(m, idx, x, xd, jdq, relief, [&](int k, double* po, double* pl, double* pb, double* pk) {
      const int i = idx[k];
      po[k] = relief->offset[i];
      pl[k] = relief->slope[i];
      pb[k] = relief->bend[i];
      pk[k] = relief->keep[i];
    });
  }
  /// Appends every pair of \p other (distances, rates, J̇q̇ and rows), in order.
  void append(const PairBatch& other) {
    const int n = other.size_;
    if (n == 0) return;
    if (size_ + n > capacity_) reserve(std::max(size_ + n, 2 * capacity_));
    x_.segment(size_, n) = other.x_.head(n);
    xd_.segment(size_, n) = other.xd_.head(n);
    jdq_.segment(size_, n) = other.jdq_.head(n);
    const int r = other.relief_end_;  // beyond r the other's pairs have none
    if (r > 0) {
      offset_.segment(size_, r) = other.offset_.head(r);
      slope_.segment(size_, r) = other.slope_.head(r);
      bend_.segment(size_, r) = other.bend_.head(r);
      keep_.segment(size_, r) = other.keep_.head(r);
      relief_end_ = size_ + r;
    }
    fill_none(size_ + r, n - r);
    J_.middleRows(size_, n) = other.J_.topRows(n);
    if (other.approach_end_ > 0) approach_end_ = size_ + other.approach_end_;
    size_ += n;
    if (size_ >= stale_end_) stale_end_ = 0;  // beyond the pairs every entry holds none
  }
  /// One past the last approaching pair (ẋ < 0). The barrier term reads rows [0, approach_end()):
  /// beyond it every pair moves away and its metric is 0. A batch that lists its approaching pairs
  /// first (BarrierPairs does) spends the term's kernel and pullback on those alone.
  [[nodiscard]] int approach_end() const { return approach_end_; }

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
  /// The reliefs' offsets (PairRelief::offset; 0 where none).
  [[nodiscard]] auto relief_offsets() const { return offset_.head(size_); }
  /// The reliefs' slopes (PairRelief::slope; 1 where none).
  [[nodiscard]] auto relief_slopes() const { return slope_.head(size_); }
  /// The reliefs' guard clearances (PairRelief::keep; +∞ where none).
  [[nodiscard]] auto relief_keeps() const { return keep_.head(size_); }
  /// The (size() × N) Jacobian rows (a view of the stored rows: row-major, each row contiguous).
  [[nodiscard]] auto J() const { return Eigen::Block<const Rows, Eigen::Dynamic, N>(J_, 0, 0, size_, N); }
  /// Row k of the Jacobian, writable.
  [[nodiscard]] auto row(int k) { return J_.row(k).template head<N>(); }
  /// Rows [\p begin, \p begin + \p n) of the Jacobian, writable (row-major).
  [[nodiscard]] auto rows(int begin, int n) { return Eigen::Block<Rows, Eigen::Dynamic, N>(J_, begin, 0, n, N); }
  /// Rows [\p begin, \p begin + \p n) as stored, padded lanes included (they must stay 0), writable.
  [[nodiscard]] auto padded_rows(int begin, int n) { return J_.middleRows(begin, n); }
  /// Row k as stored, padded (lanes N… are 0).
  [[nodiscard]] auto padded_row(int k) const { return J_.row(k); }
  /// The stored rows: row k's `padded` lanes start at row_data() + k·padded.
  [[nodiscard]] const double* row_data() const { return J_.data(); }
  /// Row k of the Jacobian.
  [[nodiscard]] auto row(int k) const { return J_.row(k).template head<N>(); }
  /// Distance of pair k.
  [[nodiscard]] double x(int k) const { return x_[k]; }
  /// Rate of pair k.
  [[nodiscard]] double xd(int k) const { return xd_[k]; }
  /// J̇q̇ of pair k.
  [[nodiscard]] double jdot_qdot(int k) const { return jdq_[k]; }
  /// The relief of pair k (PairRelief: how x(k) relates to the geometric distance).
  [[nodiscard]] PairRelief relief(int k) const { return PairRelief{offset_[k], slope_[k], bend_[k], keep_[k]}; }
  /// The geometric distance of pair k: (x(k) − offset) / slope.
  [[nodiscard]] double geometric_x(int k) const { return (x_[k] - offset_[k]) / slope_[k]; }

  /// Element \p k as a TaskState (the per-element path of generic terms).
  template <class Ctx>
  void evaluate(const Ctx& /*ctx*/, int k, TaskState<1, N>& out) const {
    out.x[0] = x_[k];
    out.xd[0] = xd_[k];
    out.J = J_.row(k).template head<N>();
    out.Jdot_qdot[0] = jdq_[k];
  }

  /// Adds Aᵀ diag(w) A, Aᵀ a and Aᵀ b (w, a, b: arrays over the whole batch, with data()) into M,
  /// va and vb; M stays exactly symmetric (internal::pull_rows).
  template <class WArr, class AArr, class BArr>
  void pull_back(const WArr& w, const AArr& a, const BArr& b, Mat<N, N>& M, Vec<N>& va, Vec<N>& vb) const {
    pull_back(size_, w, a, b, M, va, vb);
  }
  /// The same over the first \p n rows (w, a, b: arrays of n entries, with data()); one kernel
  /// pass (internal::pull_rows, in the CPU's widest compiled instruction set).
  template <class WArr, class AArr, class BArr>
  void pull_back(int n, const WArr& w, const AArr& a, const BArr& b, Mat<N, N>& M, Vec<N>& va, Vec<N>& vb) const {
    FABRICS_SIMD_CALL(pull_rows<N>, n, J_.data(), w.data(), a.data(), b.data(), M.data(), va.data(), vb.data());
  }
  /// Adds Aᵀ d (d: an array over the first \p n rows, with data()) into \p v.
  template <class DArr>
  void pull_back(int n, const DArr& d, Vec<N>& v) const {
    FABRICS_SIMD_CALL(pull_rows<N>, n, J_.data(), d.data(), v.data());
  }

  /// Scratch arrays of the batched evaluation (one term at a time uses them).
  struct Scratch {
    Eigen::ArrayXd &s0, &s1, &s2, &s3;
  };
  /// The scratch space (mutable: the batched nodes are const).
  [[nodiscard]] Scratch scratch() const { return Scratch{s0_, s1_, s2_, s3_}; }

 private:
  /// push_gathered's body: \p put(k, offset, slope, bend, keep) writes pair k's relief where \p relief is not null.
  template <class R, class Put>
  int push_gathered(int m, const int* idx, const double* x, const double* xd, const double* jdq, const R* relief, Put&& put) {
    if (size_ + m > capacity_) reserve(std::max(size_ + m, 2 * capacity_));
    const int begin = size_;
    double *__restrict px = x_.data() + begin, *__restrict pxd = xd_.data() + begin, *__restrict pc = jdq_.data() + begin;
    double *__restrict po = offset_.data() + begin, *__restrict pl = slope_.data() + begin, *__restrict pb = bend_.data() + begin,
                       *__restrict pk = keep_.data() + begin;
    int last = -1;  // the last approaching pair
    for (int k = 0; k < m; ++k) {  // one pass (the calls are short: a link pair's or a box's pairs)
      const int i = idx[k];
      px[k] = x[i];
      pxd[k] = xd[i];
      pc[k] = jdq[i];
      last = xd[i] < 0 ? k : last;
    }
    if (relief) {
      for (int k = 0; k < m; ++k) put(k, po, pl, pb, pk);
      relief_end_ = begin + m;
    } else {
      fill_none(begin, m);  // only where a past relief may be left
    }
    if (last >= 0) approach_end_ = begin + last + 1;
    size_ += m;
    if (size_ >= stale_end_) stale_end_ = 0;  // beyond the pairs every entry holds none
    return begin;
  }
  /// No relief for pairs [\p begin, \p begin + \p m) where a past relief may be left (below
  /// stale_end_; the entries beyond hold none already): constant runs (vectorised stores).
  void fill_none(int begin, int m) {
    const int n = std::min(begin + m, stale_end_) - begin;
    if (n <= 0) return;
    std::fill_n(offset_.data() + begin, n, 0.0);
    std::fill_n(slope_.data() + begin, n, 1.0);
    std::fill_n(bend_.data() + begin, n, 0.0);
    std::fill_n(keep_.data() + begin, n, std::numeric_limits<double>::infinity());
  }

  int size_ = 0, capacity_ = 0, approach_end_ = 0;
  // reliefs: the pairs from relief_end_ on have none; beyond the pairs the entries hold none from
  // stale_end_ on (below it a past pair's relief may be left: a push without one writes none there)
  int relief_end_ = 0, stale_end_ = 0;
  Eigen::ArrayXd x_, xd_, jdq_, offset_, slope_, bend_, keep_;
  Rows J_;
  mutable Eigen::ArrayXd s0_, s1_, s2_, s3_;
};

/// The barrier term of distance-space repulsion: geometry −ẋ²ψ′(x) with the directional energy.
using BarrierTerm = Term<BarrierGeometry, BarrierEnergy>;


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
    const int n = b.approach_end();  // the pairs beyond move away: metric, force and energy 0
    if (n == 0) return;
    auto s = b.scratch();
    ws.L += 0.5 * FABRICS_SIMD_CALL(barrier_term_scalars, term_.geometry().potential().params(), term_.energy(), n, b.x().data(),
                                                 b.xd().data(), b.jdot_qdot().data(), s.s0.data(), s.s1.data(), s.s2.data());
    b.pull_back(n, s.s0.head(n), s.s1.head(n), s.s2.head(n), ws.M, ws.f_e, ws.g);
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
    auto s = b.scratch();
    ws.psi += FABRICS_SIMD_CALL(barrier_potential_scalars, pot_.params(), pot_.cutoff_value(), n, b.x().data(), s.s0.data());
    b.pull_back(n, s.s0, ws.dpsi);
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
