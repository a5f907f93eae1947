/// \file
/// PairBatch<N>: a structure-of-arrays batch of scalar distance task states — distances x, rates
/// ẋ, curvature terms J̇q̇ in contiguous arrays and the Jacobian rows as one (pairs × N) matrix A,
/// stored row-major with each row padded to whole packets (PairBatch::padded lanes, the extra ones
/// 0), so a component writes a pair's row and the pullbacks read it as packets — and the barrier
/// terms evaluated over the whole batch at once.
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
#include <cmath>
#include <limits>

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
  static constexpr int padded = (N + 3) / 4 * 4;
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
    offset_.head(n) = o0;
    slope_.head(n) = l0;
    bend_.head(n) = b0;
    keep_.head(n) = k0;
    J_.topRows(n) = J0;
  }
  /// Removes every pair (keeps the capacity).
  void clear() { size_ = approach_end_ = 0; }
  /// Appends a pair and returns its index; its Jacobian row is row(k) (to be filled by the caller).
  /// \p relief says how x relates to the geometric distance (PairRelief; none by default).
  /// Past the capacity it grows (allocates): reserve enough outside the control loop.
  int push(double x, double xd, double jdot_qdot, const PairRelief& relief = {}) {
    if (size_ == capacity_) reserve(std::max(16, 2 * capacity_));
    x_[size_] = x;
    xd_[size_] = xd;
    jdq_[size_] = jdot_qdot;
    offset_[size_] = relief.offset;
    slope_[size_] = relief.slope;
    bend_[size_] = relief.bend;
    keep_[size_] = relief.keep;
    if (xd < 0) approach_end_ = size_ + 1;
    if constexpr (padded > N) J_.row(size_).template tail<padded - N>().setZero();
    return size_++;
  }
  /// Appends \p m pairs at once: pair k's distance, rate and J̇q̇ are x[idx[k]], xd[idx[k]] and
  /// jdq[idx[k]], its relief relief[idx[k]] (none where \p relief is null); their Jacobian rows are
  /// rows(begin, m), to be filled by the caller. Returns begin, the index of the first. Past the
  /// capacity it grows (allocates).
  int push_gathered(int m, const int* idx, const double* x, const double* xd, const double* jdq, const PairRelief* relief = nullptr) {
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
      for (int k = 0; k < m; ++k) {
        const PairRelief& r = relief[idx[k]];
        po[k] = r.offset;
        pl[k] = r.slope;
        pb[k] = r.bend;
        pk[k] = r.keep;
      }
    } else {  // none: constant runs (vectorised stores)
      std::fill(po, po + m, 0.0);
      std::fill(pl, pl + m, 1.0);
      std::fill(pb, pb + m, 0.0);
      std::fill(pk, pk + m, std::numeric_limits<double>::infinity());
    }
    if (last >= 0) approach_end_ = begin + last + 1;
    if constexpr (padded > N) J_.middleRows(begin, m).template rightCols<padded - N>().setZero();
    size_ += m;
    return begin;
  }
  /// Appends every pair of \p other (distances, rates, J̇q̇ and rows), in order.
  void append(const PairBatch& other) {
    const int n = other.size_;
    if (n == 0) return;
    if (size_ + n > capacity_) reserve(std::max(size_ + n, 2 * capacity_));
    x_.segment(size_, n) = other.x_.head(n);
    xd_.segment(size_, n) = other.xd_.head(n);
    jdq_.segment(size_, n) = other.jdq_.head(n);
    offset_.segment(size_, n) = other.offset_.head(n);
    slope_.segment(size_, n) = other.slope_.head(n);
    bend_.segment(size_, n) = other.bend_.head(n);
    keep_.segment(size_, n) = other.keep_.head(n);
    J_.middleRows(size_, n) = other.J_.topRows(n);
    if (other.approach_end_ > 0) approach_end_ = size_ + other.approach_end_;
    size_ += n;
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

  /// Adds Aᵀ diag(w) A, Aᵀ a and Aᵀ b (w, a, b: arrays over the batch) into M, va and vb.
  /// Row by row over whole packets: the metric as rank-1 updates wᵢ aᵢ aᵢᵀ of its lower triangle
  /// (mirrored once at the end, so M stays exactly symmetric), two accumulators each so that
  /// consecutive rows do not wait on one another.
  template <class WArr, class AArr, class BArr>
  void pull_back(const WArr& w, const AArr& a, const BArr& b, Mat<N, N>& M, Vec<N>& va, Vec<N>& vb) const {
    pull_back(size_, w, a, b, M, va, vb);
  }
  /// The same over the first \p n rows (w, a, b: arrays of n entries).
  template <class WArr, class AArr, class BArr>
  void pull_back(int n, const WArr& w, const AArr& a, const BArr& b, Mat<N, N>& M, Vec<N>& va, Vec<N>& vb) const {
    using P = Eigen::Matrix<double, padded, 1>;
    Eigen::Matrix<double, padded, N> acc0 = Eigen::Matrix<double, padded, N>::Zero(), acc1 = acc0;
    P a0 = P::Zero(), a1 = P::Zero(), b0 = P::Zero(), b1 = P::Zero();
    auto one = [&](int k, Eigen::Matrix<double, padded, N>& acc, P& sa, P& sb) {
      const auto r = column(k);
      const P t = w[k] * r;
      for (int j = 0; j < N; ++j) acc.col(j) += r[j] * t;
      sa += a[k] * r;
      sb += b[k] * r;
    };
    int k = 0;
    for (; k + 1 < n; k += 2) {
      one(k, acc0, a0, b0);
      one(k + 1, acc1, a1, b1);
    }
    if (k < n) one(k, acc0, a0, b0);
    acc0 += acc1;
    for (int j = 0; j < N; ++j) {
      M(j, j) += acc0(j, j);
      for (int i = j + 1; i < N; ++i) {
        M(i, j) += acc0(i, j);
        M(j, i) += acc0(i, j);
      }
    }
    va += (a0 + a1).template head<N>();
    vb += (b0 + b1).template head<N>();
  }
  /// Adds Aᵀ d (d: an array over the first \p n rows) into \p v.
  template <class DArr>
  void pull_back(int n, const DArr& d, Vec<N>& v) const {
    using P = Eigen::Matrix<double, padded, 1>;
    P s0 = P::Zero(), s1 = P::Zero();
    int k = 0;
    for (; k + 1 < n; k += 2) {
      s0 += d[k] * column(k);
      s1 += d[k + 1] * column(k + 1);
    }
    if (k < n) s0 += d[k] * column(k);
    v += (s0 + s1).template head<N>();
  }

  /// Scratch arrays of the batched evaluation (one term at a time uses them).
  struct Scratch {
    Eigen::ArrayXd &s0, &s1, &s2, &s3;
  };
  /// The scratch space (mutable: the batched nodes are const).
  [[nodiscard]] Scratch scratch() const { return Scratch{s0_, s1_, s2_, s3_}; }

 private:
  int size_ = 0, capacity_ = 0, approach_end_ = 0;
  Eigen::ArrayXd x_, xd_, jdq_, offset_, slope_, bend_, keep_;
  /// Stored row k as a padded column vector (the pullbacks' packets).
  [[nodiscard]] auto column(int k) const {
    return Eigen::Map<const Eigen::Matrix<double, padded, 1>, Eigen::Unaligned>(J_.data() + static_cast<std::ptrdiff_t>(k) * padded);
  }

  Rows J_;
  mutable Eigen::ArrayXd s0_, s1_, s2_, s3_;
};

/// The barrier term of distance-space repulsion: geometry −ẋ²ψ′(x) with the directional energy.
using BarrierTerm = Term<BarrierGeometry, BarrierEnergy>;

namespace internal {
/// The barrier kernels below are written once over a lane type L: Eigen's widest double packet
/// of the build (SSE2: 2 lanes, AVX: 4, AVX-512: 8) for the body of a batch, double for its tail.
/// Masks come from comparisons and select values, so the code has no branches. They live in an
/// ISA-named inline namespace: translation units built for different instruction sets get
/// differently named kernels (one definition each), and every lane computes the same formulas.
#if defined(__AVX512F__)
#define FABRICS_SIMD_NAMESPACE simd_avx512
#elif defined(__AVX__)
#define FABRICS_SIMD_NAMESPACE simd_avx
#elif defined(__SSE2__) || defined(_M_X64)
#define FABRICS_SIMD_NAMESPACE simd_sse2
#else
#define FABRICS_SIMD_NAMESPACE simd_scalar
#endif
/// FABRICS_SIMD_BEGIN / FABRICS_SIMD_END open and close that namespace (inside fabrics::internal)
/// with GCC's -Wignored-attributes silenced (packet types such as __m128d as template arguments);
/// every header with kernels over the build's packets uses them (components/repulsion.hpp,
/// control/guard.hpp).
#if defined(__GNUC__)
#define FABRICS_SIMD_BEGIN                                                                            \
  _Pragma("GCC diagnostic push") _Pragma("GCC diagnostic ignored \"-Wignored-attributes\"") inline \
      namespace FABRICS_SIMD_NAMESPACE {
#define FABRICS_SIMD_END } _Pragma("GCC diagnostic pop")
#else
#define FABRICS_SIMD_BEGIN inline namespace FABRICS_SIMD_NAMESPACE {
#define FABRICS_SIMD_END }
#endif
FABRICS_SIMD_BEGIN
namespace ep = Eigen::internal;
/// The packet of the build.
using DoublePacket = ep::packet_traits<double>::type;
/// Lanes of DoublePacket.
constexpr int kDoubleLanes = ep::packet_traits<double>::size;

/// 2ⁿ from t = n + 1.5·2⁵² (n an integer in [−1022, 0] held in t's low mantissa bits): n + 1023
/// written into the exponent bits with 64-bit integer lanes (SSE2, AVX2 and AVX-512 have them).
#if defined(EIGEN_VECTORIZE_AVX512)
#define FABRICS_EXP_POLY 1
inline __m512d two_to_rounded(__m512d t, __m512d magic) {
  const __m512i n = _mm512_sub_epi64(_mm512_castpd_si512(t), _mm512_castpd_si512(magic));
  return _mm512_castsi512_pd(_mm512_slli_epi64(_mm512_add_epi64(n, _mm512_set1_epi64(1023)), 52));
}
#elif defined(EIGEN_VECTORIZE_AVX2)
#define FABRICS_EXP_POLY 1
inline __m256d two_to_rounded(__m256d t, __m256d magic) {
  const __m256i n = _mm256_sub_epi64(_mm256_castpd_si256(t), _mm256_castpd_si256(magic));
  return _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_add_epi64(n, _mm256_set1_epi64x(1023)), 52));
}
#elif defined(EIGEN_VECTORIZE_SSE2) && !defined(EIGEN_VECTORIZE_AVX)
#define FABRICS_EXP_POLY 1
inline __m128d two_to_rounded(__m128d t, __m128d magic) {
  const __m128i n = _mm_sub_epi64(_mm_castpd_si128(t), _mm_castpd_si128(magic));
  return _mm_castsi128_pd(_mm_slli_epi64(_mm_add_epi64(n, _mm_set1_epi64x(1023)), 52));
}
#endif

/// e^x for x ≤ 0 (x below −708 is taken as −708: e^x ≈ 3e-308 instead of an underflow to 0; Eigen's
/// pexp, below, keeps e^x down to −709.78 and clamps there), on
/// packets without a division (the divider is the kernels' narrowest unit; Eigen's pexp has one,
/// and on SSE2 emulates the rounding instructions SSE2 lacks; BM_BarrierKernel compares): x = n ln2
/// + r with n rounded by the 1.5·2⁵² trick, |r| ≤ ln2/2, e^r by its Taylor series to degree 12
/// (truncation below 2.5e-16 relative) and 2ⁿ written into the exponent bits (two_to_rounded).
/// Single doubles use std::exp; AVX builds without AVX2 (no 64-bit integer lanes) Eigen's pexp.
inline double exp_nonpositive(double x) { return std::exp(x); }
#if defined(FABRICS_EXP_POLY)
inline DoublePacket exp_nonpositive(const DoublePacket& xin) {
  using L = DoublePacket;
  auto c = [](double v) { return ep::pset1<L>(v); };
  const L x = ep::pmax(xin, c(-708.0));
  const L magic = c(6755399441055744.0);  // 1.5 · 2⁵²
  const L t = ep::pmadd(x, c(1.4426950408889634), magic);
  const L n = ep::psub(t, magic);  // round(x / ln2)
  // Cody–Waite: ln2's high part (n·ln2_hi exact) and low part
  const L r = ep::psub(ep::psub(x, ep::pmul(n, c(0.693147180369123816490))), ep::pmul(n, c(1.90821492927058770002e-10)));
  // e^r = Σₖ rᵏ/k!, k ≤ 12, by Estrin's scheme (a short dependency chain, so consecutive packets overlap)
  const L r2 = ep::pmul(r, r), r4 = ep::pmul(r2, r2), r8 = ep::pmul(r4, r4);
  const L a0 = ep::pmadd(r, c(1.0), c(1.0)), a1 = ep::pmadd(r, c(1.0 / 6), c(1.0 / 2)), a2 = ep::pmadd(r, c(1.0 / 120), c(1.0 / 24)),
          a3 = ep::pmadd(r, c(1.0 / 5040), c(1.0 / 720)), a4 = ep::pmadd(r, c(1.0 / 362880), c(1.0 / 40320)),
          a5 = ep::pmadd(r, c(1.0 / 39916800), c(1.0 / 3628800));
  const L b0 = ep::pmadd(a1, r2, a0), b1 = ep::pmadd(a3, r2, a2), b2 = ep::pmadd(a5, r2, a4);
  const L d0 = ep::pmadd(b1, r4, b0), d1 = ep::pmadd(c(1.0 / 479001600), r4, b2);
  return ep::pmul(ep::pmadd(d1, r8, d0), two_to_rounded(t, magic));
}
#elif defined(EIGEN_VECTORIZE)
inline DoublePacket exp_nonpositive(const DoublePacket& x) { return ep::pexp(x); }
#endif
#undef FABRICS_EXP_POLY

/// exp(−|z|) and ψ′ of a barrier on lanes of distances \p x (no cutoff applied): the ramp's
/// z = −α(max(x, x_min) − x₀), e = exp(−|z|), ψ′ = −k_b/xₑ² − k_r σ(z) with σ(z) = 1/(1 + e) for
/// z ≥ 0 and e/(1 + e) below (as BarrierPotential::derivative), and 1/xₑ. One division gives both
/// reciprocals: q = 1/(xₑ(1 + e)), 1/xₑ = (1 + e)q and 1/(1 + e) = xₑq (a few ulp; the divider is
/// the kernels' narrowest unit).
template <class L>
struct BarrierLanes {
  L xe, z, e, d, inv;
  BarrierLanes(const BarrierParams& p, const L& x) {
    const L one = ep::pset1<L>(1.0);
    xe = ep::pmax(x, ep::pset1<L>(p.floor));
    z = ep::pmul(ep::pset1<L>(-p.sharpness), ep::psub(xe, ep::pset1<L>(p.offset)));
    e = exp_nonpositive(ep::pnegate(ep::pabs(z)));
    const L one_e = ep::padd(one, e);
    const L q = ep::pdiv(one, ep::pmul(xe, one_e));
    inv = ep::pmul(one_e, q);
    const L sigma = ep::pmul(ep::pselect(ep::pcmp_le(ep::pzero(x), z), one, e), ep::pmul(xe, q));
    d = ep::psub(ep::pnegate(ep::pmul(ep::pset1<L>(p.barrier_gain), ep::pmul(inv, inv))), ep::pmul(ep::pset1<L>(p.relu_gain), sigma));
  }
};
/// log1p(e) for e in [0, 1] by arithmetic alone: 2 atanh(s) = 2(s + s³/3 + … + s¹⁹/19) with
/// s = e/(2 + e), or ln 2 + 2 atanh((e − 1)/(e + 3)) above √2 − 1, so |s| ≤ 0.172 and the series
/// is truncated below 1e-17 relative. No 1 + e is formed, so small e keeps its relative accuracy.
template <class L>
inline L log1p_unit(const L& e) {
  const L hi = ep::pcmp_lt(ep::pset1<L>(0.41421356237309503), e);
  const L s = ep::pdiv(ep::pselect(hi, ep::psub(e, ep::pset1<L>(1.0)), e), ep::padd(e, ep::pselect(hi, ep::pset1<L>(3.0), ep::pset1<L>(2.0))));
  // Σₖ s²ᵏ/(2k + 1), k ≤ 9, by Estrin's scheme in t = s²
  auto c = [](double v) { return ep::pset1<L>(v); };
  auto fma = [](const L& a, const L& b, const L& d) { return ep::padd(ep::pmul(a, b), d); };  // a·b + d
  const L t = ep::pmul(s, s), t2 = ep::pmul(t, t), t4 = ep::pmul(t2, t2), t8 = ep::pmul(t4, t4);
  const L a0 = fma(t, c(1.0 / 3), c(1.0)), a1 = fma(t, c(1.0 / 7), c(1.0 / 5)), a2 = fma(t, c(1.0 / 11), c(1.0 / 9)),
          a3 = fma(t, c(1.0 / 15), c(1.0 / 13)), a4 = fma(t, c(1.0 / 19), c(1.0 / 17));
  const L b0 = fma(a1, t2, a0), b1 = fma(a3, t2, a2);
  const L p = fma(a4, t8, fma(b1, t4, b0));
  return ep::padd(ep::pmul(ep::pmul(ep::pset1<L>(2.0), s), p), ep::pand(hi, ep::pset1<L>(0.69314718055994531)));
}
/// Runs \p body(i, valid) over [0, n) in whole packets of kDoubleLanes: the last one reads and
/// writes lanes up to n rounded up to kDoubleLanes (the caller's arrays have that room, e.g. a
/// PairBatch's), and \p valid masks the lanes below n.
template <class Body>
inline void for_packets(int n, Body&& body) {
  using L = DoublePacket;
  const L count = ep::pset1<L>(static_cast<double>(n));
  for (int i = 0; i < n; i += kDoubleLanes) body(i, ep::pcmp_lt(ep::plset<L>(static_cast<double>(i)), count));
}
/// Loads lanes of type L from \p p.
template <class L>
inline L load(const double* p) {
  return ep::ploadu<L>(p);
}
/// Stores lanes \p v to \p p.
template <class L>
inline void store(double* p, const L& v) {
  ep::pstoreu(p, v);
}
/// Whether any lane of the comparison mask \p m is set.
#if defined(EIGEN_VECTORIZE_AVX512)
inline bool any_lane(const __m512d& m) { return _mm512_test_epi64_mask(_mm512_castpd_si512(m), _mm512_castpd_si512(m)) != 0; }
#elif defined(EIGEN_VECTORIZE_AVX)
inline bool any_lane(const __m256d& m) { return _mm256_movemask_pd(m) != 0; }
#elif defined(EIGEN_VECTORIZE_SSE2)
inline bool any_lane(const __m128d& m) { return _mm_movemask_pd(m) != 0; }
#else
template <class L>
inline bool any_lane(const L& m) { return ep::predux_any(m); }
#endif
/// Sum of the lanes.
inline double lanes_sum(const DoublePacket& v) { return ep::predux(v); }
/// A double's own value (the tail's "sum").
inline double lanes_sum(double v) { return v; }
/// Least lane.
inline double lanes_min(const DoublePacket& v) { return ep::predux_min(v); }
/// A double's own value (the tail's "minimum").
inline double lanes_min(double v) { return v; }

/// The rule of BarrierPairs::add_all over \p n candidates: candidate i is kept when x[i] < \p act
/// and (ẋ[i] < 0 or x[i] < \p range). With \p partition the kept approaching candidates' indices
/// go to \p first and the other kept ones' to \p second (each room for n), else every kept index
/// to \p first; in candidate order. Sets \p n1 and \p n2 to the counts and returns how many kept
/// candidates approach. On AVX-512 (VL) builds 8 candidates at a time: the rule as mask
/// comparisons and the indices compressed in a register (a whole 8-lane store, which the room for
/// n always holds); elsewhere, and for the last candidates, one at a time without a branch.
inline int select_pairs(int n, const double* x, const double* xd, double act, double range, bool partition, int* first, int* second,
                        int& n1, int& n2) {
  int k1 = 0, k2 = 0, approaching = 0, i = 0;
#if defined(__AVX512F__) && defined(__AVX512VL__)
  const __m512d vact = _mm512_set1_pd(act), vrange = _mm512_set1_pd(range), zero = _mm512_setzero_pd();
  __m256i idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i step = _mm256_set1_epi32(8);
  for (; i + 8 <= n; i += 8) {
    const __m512d xv = _mm512_loadu_pd(x + i), vv = _mm512_loadu_pd(xd + i);
    const __mmask8 closing = _mm512_cmp_pd_mask(vv, zero, _CMP_LT_OQ);
    const __mmask8 keep = _mm512_cmp_pd_mask(xv, vact, _CMP_LT_OQ) & (closing | _mm512_cmp_pd_mask(xv, vrange, _CMP_LT_OQ));
    const __mmask8 a = partition ? static_cast<__mmask8>(keep & closing) : keep;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(first + k1), _mm256_maskz_compress_epi32(a, idx));
    k1 += __builtin_popcount(a);
    approaching += __builtin_popcount(static_cast<unsigned>(keep & closing));
    if (partition) {
      const __mmask8 b = static_cast<__mmask8>(keep & ~closing);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(second + k2), _mm256_maskz_compress_epi32(b, idx));
      k2 += __builtin_popcount(b);
    }
    idx = _mm256_add_epi32(idx, step);
  }
#endif
  for (; i < n; ++i) {
    const bool closing = xd[i] < 0, keep = (x[i] < act) & (closing | (x[i] < range));  // no branch: bitwise
    first[k1] = i;
    k1 += keep & (closing | !partition);
    second[k2] = i;
    k2 += keep & !closing & partition;
    approaching += keep & closing;
  }
  n1 = k1;
  n2 = k2;
  return approaching;
}

/// The barrier term's per-pair scalars over a batch: metric w, energy force fₑ + wJ̇q̇, geometry
/// w(h₂ + J̇q̇), from distances x, rates ẋ and curvature terms c; returns Σ w ẋ² (= 2Lₑ). Whole
/// packets (for_packets): every array has room up to n rounded up to kDoubleLanes, as a PairBatch's.
inline double barrier_term_scalars(const BarrierParams& P, const BarrierEnergy& E, int n, const double* x, const double* xd,
                                   const double* c, double* w, double* fe, double* g) {
  using L = DoublePacket;
  L twice_L = ep::pset1<L>(0.0);
  const bool same_floor = E.floor() == P.floor;  // the energy's 1/xₑ is the geometry's (the built-in repulsions)
  for_packets(n, [&](int i, const L& valid) {
    const L zero = ep::pset1<L>(0.0);
    const L xi = load<L>(x + i), vi = load<L>(xd + i), ci = load<L>(c + i);
    const L v2 = ep::pmul(vi, vi);
    const BarrierLanes<L> b(P, xi);
    // energy: w = k(1/xₑ − 1/x_c) while approaching inside the cutoff, fₑ = −k ẋ²/(2xₑ²) above the floor
    const L inv = same_floor ? b.inv : ep::pdiv(ep::pset1<L>(1.0), ep::pmax(xi, ep::pset1<L>(E.floor())));
    const L ic = ep::pset1<L>(E.inv_cutoff());
    const L on = ep::pand(ep::pcmp_lt(vi, zero), ep::pcmp_lt(ic, inv));
    const L wi = ep::pand(on, ep::pmul(ep::pset1<L>(E.gain()), ep::psub(inv, ic)));
    const L fi = ep::pmul(ep::pmul(ep::pmul(ep::pset1<L>(-0.5 * E.gain()), v2), inv), inv);
    const L f_on = ep::pand(ep::pand(on, ep::pcmp_lt(ep::pset1<L>(E.floor()), xi)), fi);
    // geometry h₂ = ẋ² ψ′(x) (ψ′ = 0 beyond the geometry's cutoff)
    const L h = ep::pand(ep::pcmp_lt(xi, ep::pset1<L>(P.cutoff)), ep::pmul(v2, b.d));
    store(w + i, wi);
    store(fe + i, ep::padd(f_on, ep::pmul(wi, ci)));
    store(g + i, ep::pmul(wi, ep::padd(h, ci)));
    twice_L = ep::padd(twice_L, ep::pand(valid, ep::pmul(wi, v2)));
  });
  return lanes_sum(twice_L);
}

/// The forcing barrier over a batch: ψ′ (0 beyond the cutoff) into \p d; returns Σ ψ (each ψ shifted
/// by \p psi_cutoff so it is 0 at the cutoff, tangent-line continued below the floor). Whole packets,
/// as barrier_term_scalars; a packet with every distance at or beyond the cutoff stores ψ′ = 0 and
/// skips the exponential and the logarithm (it adds nothing: most pairs of an obstacle batch are
/// approaching pairs beyond the forcing range).
inline double barrier_potential_scalars(const BarrierParams& P, double psi_cutoff, int n, const double* x, double* d) {
  using L = DoublePacket;
  L psi = ep::pset1<L>(0.0);
  for_packets(n, [&](int i, const L& valid) {
    const L zero = ep::pset1<L>(0.0);
    const L xi = load<L>(x + i);
    const L in = ep::pcmp_lt(xi, ep::pset1<L>(P.cutoff));
    if (!any_lane(in)) {  // every lane beyond the cutoff: ψ′ = 0 and ψ − ψ(cutoff) = 0 (most of an obstacle batch)
      store(d + i, zero);
      return;
    }
    const BarrierLanes<L> b(P, xi);
    const L fl = ep::pset1<L>(P.floor);
    const L ramp = ep::pmul(ep::pset1<L>(P.relu_gain / P.sharpness), ep::padd(ep::pmax(b.z, zero), log1p_unit(b.e)));
    const L below = ep::pand(ep::pcmp_lt(xi, fl), ep::pmul(b.d, ep::psub(xi, fl)));  // tangent line below the floor
    const L p = ep::padd(ep::padd(ep::pmul(ep::pset1<L>(P.barrier_gain), b.inv), ramp), below);
    store(d + i, ep::pand(in, b.d));
    psi = ep::padd(psi, ep::pand(ep::pand(valid, in), ep::psub(p, ep::pset1<L>(psi_cutoff))));
  });
  return lanes_sum(psi);
}
FABRICS_SIMD_END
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
    const int n = b.approach_end();  // the pairs beyond move away: metric, force and energy 0
    if (n == 0) return;
    auto s = b.scratch();
    ws.L += 0.5 * internal::barrier_term_scalars(term_.geometry().potential().params(), term_.energy(), n, b.x().data(),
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
    ws.psi += internal::barrier_potential_scalars(pot_.params(), pot_.cutoff_value(), n, b.x().data(), s.s0.data());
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
