/// \file
/// Small neural networks with hand-written backward passes (Eigen only).
///
/// Data layout: a batch is a matrix with one sample per column (features × batch, column-major).
/// Layers hold no parameters themselves: a Network describes the structure and every parameter lives
/// in one flat vector owned by the caller (ActorCritic, Policy), so the optimizer, gradient clipping,
/// gradient reduction across threads and checkpoints all work on flat spans. Tensors are laid out as
/// PyTorch lays them out, so a checkpoint reads directly into torch modules:
///   - Linear: weight [out, in] (row-major), bias [out]; y = W x + b.
///   - Conv3d: input and output per sample in (C, D, H, W) order with W fastest (PyTorch's NCDHW for
///     one sample); weight [C_out, C_in, k_d, k_h, k_w], bias [C_out]; no padding, no dilation.
///   - Flatten keeps the (C, D, H, W) order, as torch.flatten does.
///
/// Every forward/backward runs in a caller-owned Workspace reserved for a largest batch; after
/// reserve() no pass allocates. Backward *accumulates* parameter gradients and *assigns* the input
/// gradient. Nothing here is thread-safe on one Workspace; give every thread its own.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <ppo/error.hpp>
#include <ppo/rng.hpp>

namespace ppo {

/// Index type of every dimension.
using Index = Eigen::Index;

/// Name, shape and place (offset into the flat parameter vector) of one parameter tensor.
struct TensorInfo {
  std::string name;          ///< Hierarchical name, e.g. "actor.trunk.0.weight".
  std::vector<Index> shape;  ///< PyTorch shape of the tensor.
  Index offset = 0;          ///< First element in the flat parameter vector.
  Index size() const {       ///< Number of elements.
    Index n = 1;
    for (Index d : shape) n *= d;
    return n;
  }
};

namespace internal {
/// Preallocated packing buffers for Eigen's GEMM kernel (so large products do not allocate).
template <class S>
struct GemmBuffers {
  S* a = nullptr;    ///< Packed left-hand blocks.
  S* b = nullptr;    ///< Packed right-hand blocks.
  Index size_a = 0;  ///< Capacity of a.
  Index size_b = 0;  ///< Capacity of b.
};

/// Eigen's cache blocking for an m×n×k product, with caller-provided block buffers.
template <class S>
class FixedBlocking : public Eigen::internal::level3_blocking<S, S> {
 public:
  FixedBlocking(Index m, Index n, Index k) {
    this->m_mc = m, this->m_nc = n, this->m_kc = k;
    Eigen::internal::computeProductBlockingSizes<S, S, 1>(this->m_kc, this->m_mc, this->m_nc, Index(1));
  }
  Index size_a() const { return this->m_mc * this->m_kc; }
  Index size_b() const { return this->m_kc * this->m_nc; }
  void use(S* a, S* b) { this->m_blockA = a, this->m_blockB = b; }
};

/// Packing-buffer sizes an m×n×k product needs (updates the running maxima).
template <class S>
void gemm_need(Index m, Index n, Index k, Index& need_a, Index& need_b) {
  if (m <= 0 || n <= 0 || k <= 0) return;
  FixedBlocking<S> blk(m, n, k);
  need_a = std::max(need_a, blk.size_a());
  need_b = std::max(need_b, blk.size_b());
}

/// C (m×n, column-major, leading dimension ldc) = or += A·B, where A is m×k stored column-major
/// (lda) or, if \p a_rm, row-major (lda), and likewise B (k×n). Uses Eigen's GEMM kernel with the
/// buffers in \p buf; if they are too small it falls back to an ordinary (allocating) Eigen product.
template <class S>
void gemm(Index m, Index n, Index k, const S* A, Index lda, bool a_rm, const S* B, Index ldb, bool b_rm, S* C,
          Index ldc, bool accumulate, const GemmBuffers<S>& buf) {
  using Eigen::ColMajor;
  using Eigen::RowMajor;
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  Eigen::Map<Mat, 0, Eigen::OuterStride<>> c(C, m, n, Eigen::OuterStride<>(ldc));
  if (!accumulate) c.setZero();
  if (m == 0 || n == 0 || k == 0) return;
  FixedBlocking<S> blk(m, n, k);
  if (blk.size_a() > buf.size_a || blk.size_b() > buf.size_b) {
    using RM = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    using CS = Eigen::OuterStride<>;
    if (!a_rm && !b_rm) c.noalias() += Eigen::Map<const Mat, 0, CS>(A, m, k, CS(lda)) * Eigen::Map<const Mat, 0, CS>(B, k, n, CS(ldb));
    else if (a_rm && !b_rm) c.noalias() += Eigen::Map<const RM, 0, CS>(A, m, k, CS(lda)) * Eigen::Map<const Mat, 0, CS>(B, k, n, CS(ldb));
    else if (!a_rm && b_rm) c.noalias() += Eigen::Map<const Mat, 0, CS>(A, m, k, CS(lda)) * Eigen::Map<const RM, 0, CS>(B, k, n, CS(ldb));
    else c.noalias() += Eigen::Map<const RM, 0, CS>(A, m, k, CS(lda)) * Eigen::Map<const RM, 0, CS>(B, k, n, CS(ldb));
    return;
  }
  blk.use(buf.a, buf.b);
  using Eigen::internal::general_matrix_matrix_product;
  if (!a_rm && !b_rm)
    general_matrix_matrix_product<Index, S, ColMajor, false, S, ColMajor, false, ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc, S(1), blk);
  else if (a_rm && !b_rm)
    general_matrix_matrix_product<Index, S, RowMajor, false, S, ColMajor, false, ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc, S(1), blk);
  else if (!a_rm && b_rm)
    general_matrix_matrix_product<Index, S, ColMajor, false, S, RowMajor, false, ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc, S(1), blk);
  else
    general_matrix_matrix_product<Index, S, RowMajor, false, S, RowMajor, false, ColMajor, 1>::run(m, n, k, A, lda, B, ldb, C, 1, ldc, S(1), blk);
}
}  // namespace internal

/// Base of every layer, for scalar \p S (float for training and acting, double for gradient checks).
template <class S>
class Layer {
 public:
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;       ///< Batch matrix.
  using CRef = Eigen::Ref<const Mat, 0, Eigen::OuterStride<>>;        ///< Read-only batch view.
  using MRef = Eigen::Ref<Mat, 0, Eigen::OuterStride<>>;              ///< Writable batch view.

  virtual ~Layer() = default;
  /// Input features per sample.
  virtual Index in_dim() const = 0;
  /// Output features per sample.
  virtual Index out_dim() const = 0;
  /// Number of parameters (elements) of the layer and its children.
  virtual Index num_params() const { return 0; }
  /// Appends the layer's tensors, named under \p prefix, placed from \p offset on.
  virtual void describe(const std::string& prefix, Index offset, std::vector<TensorInfo>& out) const {
    (void)prefix, (void)offset, (void)out;
  }
  /// Initialises the layer's parameters at \p p (orthogonal weights, zero biases).
  virtual void init(S* p, Rng& rng) const { (void)p, (void)rng; }
  /// Scratch elements one forward+backward of \p batch samples needs (must grow monotonically).
  virtual Index scratch_size(Index batch) const {
    (void)batch;
    return 0;
  }
  /// Floating-point operations of one forward pass per sample (2 per multiply-add).
  virtual double flops() const { return 0.0; }
  /// A one-line description of the structure (stored in checkpoints to detect mismatches).
  virtual std::string spec() const = 0;
  /// y = f(x; p). \p scratch holds scratch_size(x.cols()) elements, kept until backward.
  virtual void forward(const S* p, const CRef& x, MRef y, S* scratch, const internal::GemmBuffers<S>& gemm) const = 0;
  /// Accumulates ∂L/∂p into \p g and, if \p dx is not null, assigns ∂L/∂x; \p x, \p y and \p scratch
  /// must be those of the matching forward.
  virtual void backward(const S* p, const CRef& x, const CRef& y, const CRef& dy, MRef* dx, S* g, S* scratch,
                        const internal::GemmBuffers<S>& gemm) const = 0;
  /// Updates the GEMM packing-buffer sizes passes of \p batch samples need.
  virtual void gemm_need(Index batch, Index& need_a, Index& need_b) const { (void)batch, (void)need_a, (void)need_b; }
};

namespace internal {
/// An orthogonal (rows × cols) matrix scaled by \p gain (Saxe et al. 2014, as torch.nn.init.orthogonal_):
/// QR of a Gaussian matrix with the signs of R's diagonal folded into Q. A template (of the one
/// type Eigen::MatrixXd) so that only a file that builds a layer compiles Eigen's QR, not every
/// file that includes this header.
template <class Matrix = Eigen::MatrixXd>
Matrix orthogonal(Index rows, Index cols, double gain, Rng& rng) {
  const bool tall = rows >= cols;
  Matrix a(tall ? rows : cols, tall ? cols : rows);
  for (Index j = 0; j < a.cols(); ++j)
    for (Index i = 0; i < a.rows(); ++i) a(i, j) = rng.normal();
  Eigen::HouseholderQR<Matrix> qr(a);
  Matrix q = qr.householderQ() * Matrix::Identity(a.rows(), a.cols());
  const Matrix r = qr.matrixQR().topRows(a.cols()).template triangularView<Eigen::Upper>();
  for (Index j = 0; j < q.cols(); ++j)
    if (r(j, j) < 0) q.col(j) *= -1.0;
  return gain * (tall ? q : Matrix(q.transpose()));
}
}  // namespace internal

/// Fully connected layer y = W x + b, W ∈ R^{out×in} stored row-major (PyTorch order).
template <class S>
class Linear final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  /// A layer from \p in to \p out features; weights initialised orthogonal with gain \p gain.
  Linear(Index in, Index out, double gain = std::sqrt(2.0)) : in_(in), out_(out), gain_(gain) {
    if (in <= 0 || out <= 0) throw Error("Linear: dimensions must be positive (in " + std::to_string(in) +
                                         ", out " + std::to_string(out) + ")");
  }
  Index in_dim() const override { return in_; }
  Index out_dim() const override { return out_; }
  Index num_params() const override { return in_ * out_ + out_; }
  double flops() const override { return 2.0 * static_cast<double>(in_ * out_); }
  void describe(const std::string& prefix, Index offset, std::vector<TensorInfo>& out) const override {
    out.push_back({prefix + "weight", {out_, in_}, offset});
    out.push_back({prefix + "bias", {out_}, offset + in_ * out_});
  }
  void init(S* p, Rng& rng) const override {
    const Eigen::MatrixXd w = internal::orthogonal(out_, in_, gain_, rng);
    weight_t(p) = w.transpose().template cast<S>();
    bias(p).setZero();
  }
  std::string spec() const override {
    return "linear(" + std::to_string(in_) + "," + std::to_string(out_) + ")";
  }
  void forward(const S* p, const CRef& x, MRef y, S*, const internal::GemmBuffers<S>& gemm) const override {
    const Index n = x.cols();
    if (n == 1) {
      y.col(0).noalias() = weight_t(p).transpose() * x.col(0);  // GEMV: no packing buffers
    } else {
      internal::gemm<S>(out_, n, in_, p, in_, true, x.data(), x.outerStride(), false, y.data(), y.outerStride(), false, gemm);
    }
    y.colwise() += bias(p);
  }
  void backward(const S* p, const CRef& x, const CRef&, const CRef& dy, MRef* dx, S* g, S*, const internal::GemmBuffers<S>& gemm) const override {
    const Index n = x.cols();
    // ∂W (stored as Wᵀ, in × out) += x·dyᵀ; ∂b += Σ dy; dx = Wᵀ·dy.
    internal::gemm<S>(in_, out_, n, x.data(), x.outerStride(), false, dy.data(), dy.outerStride(), true, g, in_, true, gemm);
    bias(g) += dy.rowwise().sum();
    if (dx) internal::gemm<S>(in_, n, out_, p, in_, false, dy.data(), dy.outerStride(), false, dx->data(), dx->outerStride(), false, gemm);
  }
  void gemm_need(Index batch, Index& a, Index& b) const override {
    internal::gemm_need<S>(out_, batch, in_, a, b);
    internal::gemm_need<S>(in_, out_, batch, a, b);
    internal::gemm_need<S>(in_, batch, out_, a, b);
  }

 private:
  using MapW = Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>;
  using CMapW = Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>>;
  // Row-major W (out × in) is, read column-major, Wᵀ (in × out).
  CMapW weight_t(const S* p) const { return CMapW(p, in_, out_); }
  MapW weight_t(S* p) const { return MapW(p, in_, out_); }
  Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>> bias(const S* p) const {
    return Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>(p + in_ * out_, out_);
  }
  Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, 1>> bias(S* p) const {
    return Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, 1>>(p + in_ * out_, out_);
  }
  Index in_, out_;
  double gain_;
};

/// Shape of a 3-D volume: channels × depth × height × width.
struct Volume {
  Index c = 1, d = 1, h = 1, w = 1;  ///< Channels and extents.
  Index size() const { return c * d * h * w; }  ///< Elements per sample.
};

// Conv3d's register blocking (kBlock) and its default direct-path threshold depend on whether the
// translation unit is built for AVX-512. So that one header never gives one class two meanings,
// the class lives in an inline namespace named after that choice: units built with and without
// AVX-512 get two distinct classes (ppo::isa_avx512::Conv3d, ppo::isa_portable::Conv3d), each
// with one definition; users spell it ppo::Conv3d either way.
#if defined(__AVX512F__)
#define PPO_CONV_ISA_NAMESPACE isa_avx512
#else
#define PPO_CONV_ISA_NAMESPACE isa_portable
#endif
inline namespace PPO_CONV_ISA_NAMESPACE {

// Conv3d's vectors never cross a call (their helpers are always inlined), so GCC's note that
// their by-value ABI differs between AVX-512 and other builds does not apply.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
/// 3-D convolution without padding: per-axis kernel and stride, (C, D, H, W) layout per sample.
///
/// Two implementations (see set_direct_min_batch): (1) direct convolution vectorised across
/// samples: chunks of kLanes samples are transposed so that the samples are the fastest index;
/// every multiply-add then works on kLanes samples at once (one AVX-512 instruction for float),
/// with a block of output channels × voxels held in registers and no patch matrix; backward runs
/// the same loops for ∂W, ∂b and ∂x. (2) per sample, im2col into a voxels × patch matrix and one
/// GEMM with the weights (Eigen's kernel, preallocated packing buffers).
template <class S>
class Conv3d final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  using Mat = typename Layer<S>::Mat;
  /// Samples per vector (the chunk size of the direct convolution).
  static constexpr Index kLanes = 16;
  /// \p in input volume, \p out_channels filters, kernel (kd, kh, kw), stride (sd, sh, sw).
  Conv3d(Volume in, Index out_channels, std::array<Index, 3> kernel, std::array<Index, 3> stride,
         double gain = std::sqrt(2.0))
      : in_(in), k_(kernel), s_(stride), gain_(gain) {
    for (int a = 0; a < 3; ++a)
      if (kernel[a] <= 0 || stride[a] <= 0) throw Error("Conv3d: kernel and stride must be positive");
    const Index ext[3] = {in.d, in.h, in.w};
    for (int a = 0; a < 3; ++a)
      if (ext[a] < kernel[a])
        throw Error("Conv3d: input extent " + std::to_string(ext[a]) + " smaller than kernel " +
                    std::to_string(kernel[a]));
    if (in.c <= 0 || out_channels <= 0) throw Error("Conv3d: channel counts must be positive");
    out_ = {out_channels, (in.d - k_[0]) / s_[0] + 1, (in.h - k_[1]) / s_[1] + 1, (in.w - k_[2]) / s_[2] + 1};
    patch_ = in.c * k_[0] * k_[1] * k_[2];
    voxels_ = out_.d * out_.h * out_.w;
    // Input offsets of every patch element (relative to a voxel's corner) and of every voxel's corner.
    for (Index c = 0; c < in.c; ++c)
      for (Index a = 0; a < k_[0]; ++a)
        for (Index b = 0; b < k_[1]; ++b)
          for (Index e = 0; e < k_[2]; ++e) patch_offset_.push_back(((c * in.d + a) * in.h + b) * in.w + e);
    for (Index od = 0; od < out_.d; ++od)
      for (Index oh = 0; oh < out_.h; ++oh)
        for (Index ow = 0; ow < out_.w; ++ow)
          voxel_offset_.push_back((od * s_[0] * in.h + oh * s_[1]) * in.w + ow * s_[2]);
  }
  /// Convenience: cubic kernel \p k and stride \p s.
  Conv3d(Volume in, Index out_channels, Index k, Index s, double gain = std::sqrt(2.0))
      : Conv3d(in, out_channels, {k, k, k}, {s, s, s}, gain) {}

  /// Output volume.
  Volume output() const { return out_; }
  /// Batches of at least \p n samples take the direct lane-vectorised path, smaller ones im2col +
  /// GEMM per sample. The default, 4 on AVX-512 builds, is where the direct path wins; without
  /// AVX-512 its 16-sample vectors spill registers and im2col + GEMM is faster at every batch size,
  /// so the default there is "never". Both paths compute the same convolution (tests check both).
  void set_direct_min_batch(Index n) { direct_min_batch_ = std::max<Index>(1, n); }
  Index in_dim() const override { return in_.size(); }
  Index out_dim() const override { return out_.size(); }
  Index num_params() const override { return out_.c * patch_ + out_.c; }
  double flops() const override { return 2.0 * static_cast<double>(voxels_ * out_.c * patch_); }
  void describe(const std::string& prefix, Index offset, std::vector<TensorInfo>& out) const override {
    out.push_back({prefix + "weight", {out_.c, in_.c, k_[0], k_[1], k_[2]}, offset});
    out.push_back({prefix + "bias", {out_.c}, offset + out_.c * patch_});
  }
  void init(S* p, Rng& rng) const override {
    const Eigen::MatrixXd w = internal::orthogonal(out_.c, patch_, gain_, rng);
    Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p, out_.c, patch_) = w.template cast<S>();
    Eigen::Map<Eigen::Matrix<S, Eigen::Dynamic, 1>>(p + out_.c * patch_, out_.c).setZero();
  }
  Index scratch_size(Index) const override {
    return std::max((2 * in_dim() + out_dim()) * kLanes, 2 * voxels_ * patch_ + voxels_ * out_.c);
  }
  void gemm_need(Index batch, Index& a, Index& b) const override {
    if (batch >= direct_min_batch_) return;
    internal::gemm_need<S>(voxels_, out_.c, patch_, a, b);
    internal::gemm_need<S>(patch_, out_.c, voxels_, a, b);
    internal::gemm_need<S>(voxels_, patch_, out_.c, a, b);
  }
  std::string spec() const override {
    auto v = [](Index a, Index b, Index c) {
      return std::to_string(a) + "x" + std::to_string(b) + "x" + std::to_string(c);
    };
    return "conv3d(" + std::to_string(in_.c) + "," + std::to_string(out_.c) + ",in" + v(in_.d, in_.h, in_.w) +
           ",k" + v(k_[0], k_[1], k_[2]) + ",s" + v(s_[0], s_[1], s_[2]) + ")";
  }

  // yt(c0..c0+cb, all voxels) = bias + W·x with CB channels × VB voxels of accumulators: the
  // voxels that fill whole blocks, then the rest one at a time.
  template <Index CB, Index VB>
  void forward_block(const S* p, const S* xt, S* yt, Index c0, Index cb) const {
    const Index whole = voxels_ - voxels_ % VB;
    forward_voxels<CB, VB>(p, xt, yt, c0, cb, 0, whole);
    forward_voxels<CB, 1>(p, xt, yt, c0, cb, whole, voxels_);
  }
  // The same for voxels [v0, v1), (v1 − v0) a multiple of VB.
  template <Index CB, Index VB>
  void forward_voxels(const S* p, const S* xt, S* yt, Index c0, Index cb, Index v0, Index v1) const {
    const S* bias = p + out_.c * patch_;
    for (Index v = v0; v < v1; v += VB) {
      Vec acc[VB][CB];
      for (Index c = 0; c < CB; ++c)
        for (Index j = 0; j < VB; ++j) acc[j][c] = splat(c < cb ? bias[c0 + c] : S(0));
      const S* xv[VB];
      for (Index j = 0; j < VB; ++j) xv[j] = xt + voxel_offset_[v + j] * kLanes;
      for (Index q = 0; q < patch_; ++q) {
        const Index o = patch_offset_[q] * kLanes;
        Vec in[VB];
        for (Index j = 0; j < VB; ++j) in[j] = load(xv[j] + o);
        const S* w = p + c0 * patch_ + q;
        for (Index c = 0; c < CB; ++c)
          if (c < cb) {
            const S wc = w[c * patch_];
            for (Index j = 0; j < VB; ++j) acc[j][c] += wc * in[j];
          }
      }
      for (Index c = 0; c < cb; ++c)
        for (Index j = 0; j < VB; ++j) store(yt + ((c0 + c) * voxels_ + v + j) * kLanes, acc[j][c]);
    }
  }

  void forward(const S* p, const CRef& x, MRef y, S* scratch, const internal::GemmBuffers<S>& gemm) const override {
    if (x.cols() < direct_min_batch_) return forward_small(p, x, y, scratch, gemm);
    S* xt = scratch;
    S* yt = xt + in_dim() * kLanes;
    for (Index b0 = 0; b0 < x.cols(); b0 += kLanes) {
      const Index n = std::min(kLanes, x.cols() - b0);
      to_lanes(x, b0, n, in_dim(), xt);
      for (Index c0 = 0; c0 < out_.c; c0 += kBlock) {
        const Index cb = std::min(kBlock, out_.c - c0);
        // Output-channel × voxel register blocks: every weight broadcast serves VB voxels.
        if (cb > kBlock / 2) forward_block<kBlock, 2>(p, xt, yt, c0, cb);
        else forward_block<kBlock / 2, 4>(p, xt, yt, c0, cb);
      }
      from_lanes(yt, b0, n, out_dim(), y);
    }
  }

  void backward(const S* p, const CRef& x, const CRef&, const CRef& dy, MRef* dx, S* g, S* scratch,
                const internal::GemmBuffers<S>& gemm) const override {
    if (x.cols() < direct_min_batch_) return backward_small(p, x, dy, dx, g, scratch, gemm);
    S* xt = scratch;
    S* dyt = xt + in_dim() * kLanes;
    S* dxt = dyt + out_dim() * kLanes;
    S* gb = g + out_.c * patch_;
    for (Index b0 = 0; b0 < x.cols(); b0 += kLanes) {
      const Index n = std::min(kLanes, x.cols() - b0);
      to_lanes(x, b0, n, in_dim(), xt);
      to_lanes(dy, b0, n, out_dim(), dyt);  // padded lanes are zero: they add nothing below
      for (Index c = 0; c < out_.c; ++c) {
        Vec acc = splat(S(0));
        for (Index v = 0; v < voxels_; ++v) acc += load(dyt + (c * voxels_ + v) * kLanes);
        gb[c] += hsum(acc);
      }
      for (Index c0 = 0; c0 < out_.c; c0 += kBlock) {
        const Index cb = std::min(kBlock, out_.c - c0);
        for (Index q = 0; q < patch_; ++q) {  // ∂W(c, q) = Σ_v Σ_lanes dy(c, v)·x(v + q)
          Vec acc[kBlock];
          for (Index c = 0; c < kBlock; ++c) acc[c] = splat(S(0));
          for (Index v = 0; v < voxels_; ++v) {
            const Vec xv = load(xt + (voxel_offset_[v] + patch_offset_[q]) * kLanes);
            for (Index c = 0; c < kBlock; ++c)
              if (c < cb) acc[c] += load(dyt + ((c0 + c) * voxels_ + v) * kLanes) * xv;
          }
          for (Index c = 0; c < cb; ++c) g[(c0 + c) * patch_ + q] += hsum(acc[c]);
        }
      }
      if (!dx) continue;
      std::fill(dxt, dxt + in_dim() * kLanes, S(0));
      for (Index c0 = 0; c0 < out_.c; c0 += kBlock) {
        const Index cb = std::min(kBlock, out_.c - c0);
        for (Index v = 0; v < voxels_; ++v) {  // ∂x(v + q) += Σ_c W(c, q)·dy(c, v)
          Vec d[kBlock];
          for (Index c = 0; c < kBlock; ++c) d[c] = c < cb ? load(dyt + ((c0 + c) * voxels_ + v) * kLanes) : splat(S(0));
          S* dx0 = dxt + voxel_offset_[v] * kLanes;
          for (Index q = 0; q < patch_; ++q) {
            const S* w = p + c0 * patch_ + q;
            Vec acc = load(dx0 + patch_offset_[q] * kLanes);
            for (Index c = 0; c < kBlock; ++c)
              if (c < cb) acc += w[c * patch_] * d[c];
            store(dx0 + patch_offset_[q] * kLanes, acc);
          }
        }
      }
      from_lanes(dxt, b0, n, in_dim(), *dx);
    }
  }

 private:
  // kLanes samples of S as one vector (GCC/Clang vector extension: lowered to the widest vectors
  // of the target — one AVX-512 register for float, several SSE/AVX registers otherwise).
  typedef S Vec __attribute__((vector_size(sizeof(S) * kLanes)));
  // Output channels held in registers at once: 8 vectors fit AVX-512's 32 registers with room to
  // spare; narrower targets split each vector, so fewer channels avoid spills.
#if defined(__AVX512F__)
  static constexpr Index kBlock = 8;
#else
  static constexpr Index kBlock = 4;
#endif
  // Always inlined: a vector passed by value would follow a different calling convention in
  // translation units built with and without AVX-512, so no call to these may remain.
  __attribute__((always_inline)) static inline Vec load(const S* ptr) {
    Vec v;
    std::memcpy(&v, ptr, sizeof(Vec));
    return v;
  }
  __attribute__((always_inline)) static inline Vec splat(S x) {
    Vec v;
    for (Index l = 0; l < kLanes; ++l) v[l] = x;
    return v;
  }
  static void store(S* ptr, const Vec& v) { std::memcpy(ptr, &v, sizeof(Vec)); }
  static S hsum(const Vec& v) {
    S s = 0;
    for (Index l = 0; l < kLanes; ++l) s += v[l];
    return s;
  }
  void forward_small(const S* p, const CRef& x, MRef& y, S* scratch, const internal::GemmBuffers<S>& gemm) const {
    Eigen::Map<Mat> cols(scratch, voxels_, patch_);
    Eigen::Map<Mat> out(scratch + 2 * voxels_ * patch_, voxels_, out_.c);
    const S* bias = p + out_.c * patch_;
    for (Index j = 0; j < x.cols(); ++j) {
      im2col(x.col(j).data(), cols);
      // out (voxels × C_out) = cols · Wᵀ, W stored row-major [C_out, patch].
      internal::gemm<S>(voxels_, out_.c, patch_, cols.data(), voxels_, false, p, patch_, false, out.data(), voxels_, false, gemm);
      for (Index c = 0; c < out_.c; ++c) y.col(j).segment(c * voxels_, voxels_).array() = out.col(c).array() + bias[c];
    }
  }
  void backward_small(const S* p, const CRef& x, const CRef& dy, MRef* dx, S* g, S* scratch,
                      const internal::GemmBuffers<S>& gemm) const {
    Eigen::Map<Mat> cols(scratch, voxels_, patch_);
    Eigen::Map<Mat> dcols(scratch + voxels_ * patch_, voxels_, patch_);
    Eigen::Map<Mat> dout(scratch + 2 * voxels_ * patch_, voxels_, out_.c);
    S* gb = g + out_.c * patch_;
    for (Index j = 0; j < x.cols(); ++j) {
      for (Index c = 0; c < out_.c; ++c) dout.col(c) = dy.col(j).segment(c * voxels_, voxels_);
      im2col(x.col(j).data(), cols);
      // ∂W stored as (patch × C_out) column-major = [C_out, patch] row-major: += colsᵀ · dout.
      internal::gemm<S>(patch_, out_.c, voxels_, cols.data(), voxels_, true, dout.data(), voxels_, false, g, patch_, true, gemm);
      for (Index c = 0; c < out_.c; ++c) gb[c] += dout.col(c).sum();
      if (dx) {
        internal::gemm<S>(voxels_, patch_, out_.c, dout.data(), voxels_, false, p, patch_, true, dcols.data(), voxels_, false, gemm);
        col2im(dcols, dx->col(j).data());
      }
    }
  }
  // cols(v, (c, a, b, e)) = x(c, od·sd + a, oh·sh + b, ow·sw + e).
  void im2col(const S* src, Eigen::Map<Mat>& cols) const {
    for (Index q = 0; q < patch_; ++q) {
      S* dst = cols.col(q).data();
      for (Index v = 0; v < voxels_; ++v) dst[v] = src[voxel_offset_[v] + patch_offset_[q]];
    }
  }
  void col2im(const Eigen::Map<Mat>& dcols, S* dst) const {
    std::fill(dst, dst + in_dim(), S(0));
    for (Index q = 0; q < patch_; ++q) {
      const S* src = dcols.col(q).data();
      for (Index v = 0; v < voxels_; ++v) dst[voxel_offset_[v] + patch_offset_[q]] += src[v];
    }
  }

  // dst[f·L + l] = src(f, b0 + l) for l < n, 0 for the padded lanes.
  static void to_lanes(const CRef& src, Index b0, Index n, Index features, S* dst) {
    if (n < kLanes) std::fill(dst, dst + features * kLanes, S(0));
    for (Index f0 = 0; f0 < features; f0 += kTile) {  // tiles stay in L1 while they are scattered
      const Index f1 = std::min(features, f0 + kTile);
      for (Index l = 0; l < n; ++l) {
        const S* col = src.col(b0 + l).data();
        for (Index f = f0; f < f1; ++f) dst[f * kLanes + l] = col[f];
      }
    }
  }
  static void from_lanes(const S* src, Index b0, Index n, Index features, MRef& dst) {
    for (Index f0 = 0; f0 < features; f0 += kTile) {
      const Index f1 = std::min(features, f0 + kTile);
      for (Index l = 0; l < n; ++l) {
        S* col = dst.col(b0 + l).data();
        for (Index f = f0; f < f1; ++f) col[f] = src[f * kLanes + l];
      }
    }
  }
  static constexpr Index kTile = 64;

  Volume in_, out_;
  std::array<Index, 3> k_, s_;
  double gain_;
  Index patch_ = 0, voxels_ = 0;
  std::vector<Index> patch_offset_, voxel_offset_;
#if defined(__AVX512F__)
  Index direct_min_batch_ = 4;
#else
  Index direct_min_batch_ = std::numeric_limits<Index>::max();
#endif
};

}  // namespace PPO_CONV_ISA_NAMESPACE

#pragma GCC diagnostic pop

/// Element-wise activations.
enum class Activation {
  kReLU,  ///< max(0, x)
  kELU,   ///< x for x > 0, eˣ − 1 otherwise (α = 1)
  kTanh,  ///< tanh x
};

/// Returns "relu", "elu" or "tanh".
inline const char* to_string(Activation a) {
  switch (a) {
    case Activation::kReLU: return "relu";
    case Activation::kELU: return "elu";
    default: return "tanh";
  }
}

/// Element-wise activation layer of width \p dim.
template <class S>
class Elementwise final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  /// Activation \p a on \p dim features.
  Elementwise(Activation a, Index dim) : a_(a), dim_(dim) {
    if (dim <= 0) throw Error("activation: dimension must be positive");
  }
  Index in_dim() const override { return dim_; }
  Index out_dim() const override { return dim_; }
  std::string spec() const override { return to_string(a_); }
  /// The activation.
  Activation activation() const { return a_; }
  void forward(const S*, const CRef& x, MRef y, S*, const internal::GemmBuffers<S>&) const override {
    switch (a_) {
      case Activation::kReLU: y = x.cwiseMax(S(0)); break;
      case Activation::kELU:  // max(x, 0) + e^min(x, 0) − 1: branch-free, vectorises
        y.array() = x.array().max(S(0)) + x.array().min(S(0)).exp() - S(1);
        break;
      case Activation::kTanh: y.array() = x.array().tanh(); break;
    }
  }
  void backward(const S*, const CRef& x, const CRef& y, const CRef& dy, MRef* dx, S*, S*,
                const internal::GemmBuffers<S>&) const override {
    if (!dx) return;
    switch (a_) {
      case Activation::kReLU: dx->array() = (x.array() > S(0)).select(dy.array(), S(0)); break;
      case Activation::kELU:
        dx->array() = (x.array() > S(0)).select(dy.array(), dy.array() * (y.array() + S(1)));
        break;
      case Activation::kTanh: dx->array() = dy.array() * (S(1) - y.array().square()); break;
    }
  }

 private:
  Activation a_;
  Index dim_;
};

/// Flatten: the identity on the flat (C, D, H, W) layout; kept so a network reads like its PyTorch twin.
template <class S>
class Flatten final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  /// Flattens \p dim features (already flat in memory).
  explicit Flatten(Index dim) : dim_(dim) {}
  Index in_dim() const override { return dim_; }
  Index out_dim() const override { return dim_; }
  std::string spec() const override { return "flatten"; }
  void forward(const S*, const CRef& x, MRef y, S*, const internal::GemmBuffers<S>&) const override { y = x; }
  void backward(const S*, const CRef&, const CRef&, const CRef& dy, MRef* dx, S*, S*,
                const internal::GemmBuffers<S>&) const override {
    if (dx) *dx = dy;
  }

 private:
  Index dim_;
};

/// Layers applied one after the other. Intermediate activations live in the scratch buffer.
template <class S>
class Sequential final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  using Mat = typename Layer<S>::Mat;
  Sequential() = default;
  /// Appends \p layer; its input width must equal the current output width.
  Sequential& add(std::unique_ptr<Layer<S>> layer) {
    if (!layers_.empty() && layer->in_dim() != layers_.back()->out_dim())
      throw Error("Sequential: layer " + std::to_string(layers_.size()) + " (" + layer->spec() + ") expects " +
                  std::to_string(layer->in_dim()) + " inputs, previous layer gives " +
                  std::to_string(layers_.back()->out_dim()));
    layers_.push_back(std::move(layer));
    return *this;
  }
  /// Appends a Linear layer (gain √2 unless given).
  Sequential& linear(Index out, double gain = std::sqrt(2.0)) {
    return add(std::make_unique<Linear<S>>(out_dim(), out, gain));
  }
  /// Appends an activation of the current width.
  Sequential& act(Activation a) { return add(std::make_unique<Elementwise<S>>(a, out_dim())); }
  /// Number of layers.
  std::size_t size() const { return layers_.size(); }
  /// Layer \p i.
  const Layer<S>& layer(std::size_t i) const { return *layers_.at(i); }

  Index in_dim() const override { return layers_.empty() ? 0 : layers_.front()->in_dim(); }
  Index out_dim() const override { return layers_.empty() ? 0 : layers_.back()->out_dim(); }
  Index num_params() const override {
    Index n = 0;
    for (const auto& l : layers_) n += l->num_params();
    return n;
  }
  void describe(const std::string& prefix, Index offset, std::vector<TensorInfo>& out) const override {
    for (std::size_t i = 0; i < layers_.size(); ++i) {
      layers_[i]->describe(prefix + std::to_string(i) + ".", offset, out);
      offset += layers_[i]->num_params();
    }
  }
  void init(S* p, Rng& rng) const override {
    for (const auto& l : layers_) {
      l->init(p, rng);
      p += l->num_params();
    }
  }
  Index scratch_size(Index batch) const override {
    Index n = 0, widest = 0;
    for (std::size_t i = 0; i < layers_.size(); ++i) {
      if (i + 1 < layers_.size()) n += layers_[i]->out_dim() * batch;
      widest = std::max(widest, layers_[i]->in_dim());
      n += layers_[i]->scratch_size(batch);
    }
    return n + 2 * widest * batch;
  }
  std::string spec() const override {
    std::string s = "seq[";
    for (std::size_t i = 0; i < layers_.size(); ++i) s += (i ? ";" : "") + layers_[i]->spec();
    return s + "]";
  }

  void forward(const S* p, const CRef& x, MRef y, S* scratch, const internal::GemmBuffers<S>& gemm) const override {
    if (layers_.empty()) throw Error("Sequential: no layers");
    const Index batch = x.cols();
    S* act = scratch;
    S* child = child_scratch(scratch, batch);
    const S* in_ptr = nullptr;
    for (std::size_t i = 0; i < layers_.size(); ++i) {
      const Layer<S>& l = *layers_[i];
      const bool last = i + 1 == layers_.size();
      Eigen::Map<Mat> out_buf(act, l.out_dim(), batch);
      if (i == 0) {
        if (last) l.forward(p, x, y, child, gemm);
        else l.forward(p, x, out_buf, child, gemm);
      } else {
        Eigen::Map<const Mat> in(in_ptr, l.in_dim(), batch);
        if (last) l.forward(p, in, y, child, gemm);
        else l.forward(p, in, out_buf, child, gemm);
      }
      in_ptr = act;
      if (!last) act += l.out_dim() * batch;
      p += l.num_params();
      child += l.scratch_size(batch);
    }
  }

  void backward(const S* p, const CRef& x, const CRef& y, const CRef& dy, MRef* dx, S* g, S* scratch,
                const internal::GemmBuffers<S>& gemm) const override {
    const Index batch = x.cols();
    // Locate every layer's input, parameters and scratch as forward laid them out.
    const std::size_t L = layers_.size();
    S* grad_a = grad_buffers(scratch, batch);
    S* grad_b = grad_a + widest() * batch;
    Index p_off = num_params(), a_off = activations_size(batch), c_off = scratch_size(batch) - 2 * widest() * batch;
    const S* upstream = nullptr;  // dy of layer i (null: the caller's dy)
    for (std::size_t k = L; k-- > 0;) {
      const Layer<S>& l = *layers_[k];
      p_off -= l.num_params();
      c_off -= l.scratch_size(batch);
      const Index in_off = k == 0 ? 0 : a_off - l.in_dim() * batch;
      S* child = scratch + c_off;
      Eigen::Map<const Mat> in_map(scratch + in_off, l.in_dim(), batch);
      Eigen::Map<const Mat> out_map(scratch + a_off, l.out_dim(), batch);
      Eigen::Map<const Mat> up_map(upstream ? upstream : grad_a, l.out_dim(), batch);
      Eigen::Map<Mat> down_map(grad_b, l.in_dim(), batch);
      const bool last = k + 1 == L;
      const CRef in_ref = k == 0 ? CRef(x) : CRef(in_map);
      const CRef out_ref = last ? CRef(y) : CRef(out_map);
      const CRef up_ref = last ? CRef(dy) : CRef(up_map);
      if (k == 0) {
        l.backward(p + p_off, in_ref, out_ref, up_ref, dx, g + p_off, child, gemm);
      } else {
        MRef down(down_map);
        l.backward(p + p_off, in_ref, out_ref, up_ref, &down, g + p_off, child, gemm);
        upstream = grad_b;
        std::swap(grad_a, grad_b);
        a_off = in_off;
      }
    }
  }

  void gemm_need(Index batch, Index& a, Index& b) const override {
    for (const auto& l : layers_) l->gemm_need(batch, a, b);
  }
  double flops() const override {
    double f = 0;
    for (const auto& l : layers_) f += l->flops();
    return f;
  }

 private:
  Index activations_size(Index batch) const {
    Index n = 0;
    for (std::size_t i = 0; i + 1 < layers_.size(); ++i) n += layers_[i]->out_dim() * batch;
    return n;
  }
  Index widest() const {
    Index w = 0;
    for (const auto& l : layers_) w = std::max(w, l->in_dim());
    return w;
  }
  S* child_scratch(S* scratch, Index batch) const { return scratch + activations_size(batch); }
  S* grad_buffers(S* scratch, Index batch) const { return scratch + scratch_size(batch) - 2 * widest() * batch; }

  std::vector<std::unique_ptr<Layer<S>>> layers_;
};

/// Several input heads, each reading a contiguous slice of the input, their outputs concatenated
/// (in the order added) into one vector for a trunk. Slices must not overlap; inputs no head reads
/// get zero gradient.
template <class S>
class Heads final : public Layer<S> {
 public:
  using typename Layer<S>::CRef;
  using typename Layer<S>::MRef;
  /// Heads over an input of \p in_dim features.
  explicit Heads(Index in_dim) : in_(in_dim) {}
  /// Adds head \p name reading inputs [offset, offset + net->in_dim()).
  Heads& add(std::string name, Index offset, std::unique_ptr<Layer<S>> net) {
    const Index len = net->in_dim();
    if (offset < 0 || offset + len > in_)
      throw Error("Heads: head '" + name + "' reads [" + std::to_string(offset) + ", " +
                  std::to_string(offset + len) + ") outside the " + std::to_string(in_) + " inputs");
    for (const auto& h : heads_)
      if (offset < h.offset + h.net->in_dim() && h.offset < offset + len)
        throw Error("Heads: head '" + name + "' overlaps head '" + h.name + "'");
    heads_.push_back({std::move(name), offset, out_, std::move(net)});
    out_ += heads_.back().net->out_dim();
    return *this;
  }
  Index in_dim() const override { return in_; }
  Index out_dim() const override { return out_; }
  Index num_params() const override {
    Index n = 0;
    for (const auto& h : heads_) n += h.net->num_params();
    return n;
  }
  void describe(const std::string& prefix, Index offset, std::vector<TensorInfo>& out) const override {
    for (const auto& h : heads_) {
      h.net->describe(prefix + h.name + ".", offset, out);
      offset += h.net->num_params();
    }
  }
  void init(S* p, Rng& rng) const override {
    for (const auto& h : heads_) {
      h.net->init(p, rng);
      p += h.net->num_params();
    }
  }
  Index scratch_size(Index batch) const override {
    Index n = 0;
    for (const auto& h : heads_) n += h.net->scratch_size(batch);
    return n;
  }
  std::string spec() const override {
    std::string s = "heads(" + std::to_string(in_) + ")[";
    for (std::size_t i = 0; i < heads_.size(); ++i)
      s += (i ? "|" : "") + heads_[i].name + "@" + std::to_string(heads_[i].offset) + ":" + heads_[i].net->spec();
    return s + "]";
  }
  void gemm_need(Index batch, Index& a, Index& b) const override {
    for (const auto& h : heads_) h.net->gemm_need(batch, a, b);
  }
  double flops() const override {
    double f = 0;
    for (const auto& h : heads_) f += h.net->flops();
    return f;
  }
  void forward(const S* p, const CRef& x, MRef y, S* scratch, const internal::GemmBuffers<S>& gemm) const override {
    for (const auto& h : heads_) {
      h.net->forward(p, x.middleRows(h.offset, h.net->in_dim()), y.middleRows(h.out_offset, h.net->out_dim()),
                     scratch, gemm);
      p += h.net->num_params();
      scratch += h.net->scratch_size(x.cols());
    }
  }
  void backward(const S* p, const CRef& x, const CRef& y, const CRef& dy, MRef* dx, S* g, S* scratch,
                const internal::GemmBuffers<S>& gemm) const override {
    if (dx) dx->setZero();
    for (const auto& h : heads_) {
      const Index n_in = h.net->in_dim(), n_out = h.net->out_dim();
      if (dx) {
        MRef d = dx->middleRows(h.offset, n_in);
        h.net->backward(p, x.middleRows(h.offset, n_in), y.middleRows(h.out_offset, n_out),
                        dy.middleRows(h.out_offset, n_out), &d, g, scratch, gemm);
      } else {
        h.net->backward(p, x.middleRows(h.offset, n_in), y.middleRows(h.out_offset, n_out),
                        dy.middleRows(h.out_offset, n_out), nullptr, g, scratch, gemm);
      }
      p += h.net->num_params();
      g += h.net->num_params();
      scratch += h.net->scratch_size(x.cols());
    }
  }

 private:
  struct Head {
    std::string name;
    Index offset, out_offset;
    std::unique_ptr<Layer<S>> net;
  };
  Index in_, out_ = 0;
  std::vector<Head> heads_;
};

/// Preallocated buffers for passes of up to capacity() samples through one Network.
template <class S>
struct Workspace {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;  ///< Batch matrix.
  Eigen::Matrix<S, Eigen::Dynamic, 1> scratch;  ///< Layer scratch (activations, im2col, gradients).
  Mat output;                                    ///< out_dim × capacity.
  Eigen::Matrix<S, Eigen::Dynamic, 1> gemm_a, gemm_b;  ///< GEMM packing buffers.
  Index capacity = 0;                            ///< Largest batch.
  /// The packing buffers as layers take them.
  internal::GemmBuffers<S> gemm() { return {gemm_a.data(), gemm_b.data(), gemm_a.size(), gemm_b.size()}; }
};

/// A network structure (a root layer) with named parameter tensors over a flat parameter vector.
template <class S>
class Network {
 public:
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;  ///< Batch matrix.
  using CRef = typename Layer<S>::CRef;                           ///< Read-only batch view.
  using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;             ///< Flat parameters.

  /// Wraps \p root; tensors are named "<name>.<path>".
  Network(std::string name, std::unique_ptr<Layer<S>> root) : name_(std::move(name)), root_(std::move(root)) {
    root_->describe(name_ + ".", 0, tensors_);
  }
  /// Input features.
  Index in_dim() const { return root_->in_dim(); }
  /// Output features.
  Index out_dim() const { return root_->out_dim(); }
  /// Parameter count.
  Index num_params() const { return root_->num_params(); }
  /// Named tensors (offsets relative to this network's first parameter).
  const std::vector<TensorInfo>& tensors() const { return tensors_; }
  /// Structure description.
  std::string spec() const { return root_->spec(); }
  /// The root layer.
  const Layer<S>& root() const { return *root_; }
  /// Orthogonal initialisation of the parameters at \p p.
  void init(S* p, Rng& rng) const { root_->init(p, rng); }
  /// Sizes \p ws for batches of up to \p capacity samples (allocates; call outside hot loops).
  void reserve(Workspace<S>& ws, Index capacity) const {
    ws.capacity = capacity;
    ws.scratch.setZero(root_->scratch_size(capacity));
    ws.output.setZero(out_dim(), capacity);
    // Blocking sizes depend on the product shape; take the largest over every batch size.
    Index a = 0, b = 0;
    for (Index n = 1; n <= capacity; ++n) root_->gemm_need(n, a, b);
    ws.gemm_a.setZero(a);
    ws.gemm_b.setZero(b);
  }
  /// Forward pass of the columns of \p x; returns a view of the out_dim × x.cols() output in \p ws.
  auto forward(const S* p, Workspace<S>& ws, const CRef& x) const {
    check(ws, x);
    auto y = ws.output.leftCols(x.cols());
    root_->forward(p, x, y, ws.scratch.data(), ws.gemm());
    return y;
  }
  /// Backward pass after forward(p, ws, x): accumulates ∂L/∂p into \p g for output gradient \p dy.
  void backward(const S* p, Workspace<S>& ws, const CRef& x, const CRef& dy, S* g) const {
    check(ws, x);
    if (dy.rows() != out_dim() || dy.cols() != x.cols())
      throw Error("network '" + name_ + "': output gradient is " + std::to_string(dy.rows()) + "×" +
                  std::to_string(dy.cols()) + ", expected " + std::to_string(out_dim()) + "×" +
                  std::to_string(x.cols()));
    root_->backward(p, x, ws.output.leftCols(x.cols()), dy, nullptr, g, ws.scratch.data(), ws.gemm());
  }

 private:
  void check(const Workspace<S>& ws, const CRef& x) const {
    if (x.rows() != in_dim())
      throw Error("network '" + name_ + "': input has " + std::to_string(x.rows()) + " features, expected " +
                  std::to_string(in_dim()));
    if (x.cols() > ws.capacity)
      throw Error("network '" + name_ + "': batch of " + std::to_string(x.cols()) +
                  " exceeds the workspace capacity " + std::to_string(ws.capacity));
  }
  std::string name_;
  std::unique_ptr<Layer<S>> root_;
  std::vector<TensorInfo> tensors_;
};

/// A multilayer perceptron: in → hidden... (activation after each) → out (no activation), output
/// layer gain \p out_gain (0.01 for a policy mean, 1 for a value: CleanRL/rl-games practice).
template <class S>
std::unique_ptr<Sequential<S>> mlp(Index in, const std::vector<Index>& hidden, Index out, Activation act,
                                   double out_gain) {
  auto net = std::make_unique<Sequential<S>>();
  Index width = in;
  for (Index h : hidden) {
    net->add(std::make_unique<Linear<S>>(width, h));
    net->act(act);
    width = h;
  }
  net->add(std::make_unique<Linear<S>>(width, out, out_gain));
  return net;
}

/// Sizes of the thesis's observation (Table 3.2 / 3.4): a basis-point-set volume, an exploration
/// map volume, then `proprio` flat features, concatenated in that order.
struct ThesisInputs {
  Volume bps{3, 16, 16, 16};      ///< Static basis point set: vectors to the nearest obstacle point.
  Volume explore{1, 20, 20, 20};  ///< Exploration map of visited cells (c = 0: no map, no head).
  Index proprio = 0;              ///< Remaining features (goal and EE keypoints, joint states, ...).
  Index size() const { return bps.size() + explore_size() + proprio; }  ///< Observation width.
  Index explore_size() const { return explore.c > 0 ? explore.size() : 0; }  ///< Width of the map (0 when absent).
};

/// The thesis's network (Table 3.4): BPS head Conv3d 3→8 k4 s2, 8→16 k3 s2, 16→32 k2 s1 (+ReLU);
/// exploration head Conv3d 1→4 k4 s2, 4→8 k3 s2, 8→16 k3 s1 (+ReLU); proprioception FC 256 ELU;
/// concatenation; trunk 512-256-128 ELU; linear output of \p out features with gain \p out_gain.
template <class S>
std::unique_ptr<Sequential<S>> thesis_network(const ThesisInputs& in, Index out, double out_gain) {
  if (in.proprio <= 0) throw Error("thesis_network: proprioception width must be positive");
  auto conv_head = [](Volume v, std::array<Index, 3> ch, std::array<Index, 3> k, std::array<Index, 3> s) {
    auto head = std::make_unique<Sequential<S>>();
    for (int i = 0; i < 3; ++i) {
      auto conv = std::make_unique<Conv3d<S>>(v, ch[i], k[i], s[i]);
      v = conv->output();
      head->add(std::move(conv));
      head->act(Activation::kReLU);
    }
    head->add(std::make_unique<Flatten<S>>(v.size()));
    return head;
  };
  auto heads = std::make_unique<Heads<S>>(in.size());
  heads->add("bps", 0, conv_head(in.bps, {8, 16, 32}, {4, 3, 2}, {2, 2, 1}));
  if (in.explore.c > 0) heads->add("explore", in.bps.size(), conv_head(in.explore, {4, 8, 16}, {4, 3, 3}, {2, 2, 1}));
  auto proprio = std::make_unique<Sequential<S>>();
  proprio->add(std::make_unique<Linear<S>>(in.proprio, 256));
  proprio->act(Activation::kELU);
  heads->add("proprio", in.bps.size() + in.explore_size(), std::move(proprio));
  auto net = std::make_unique<Sequential<S>>();
  net->add(std::move(heads));
  for (Index h : {512, 256, 128}) {
    net->linear(h);
    net->act(Activation::kELU);
  }
  net->linear(out, out_gain);
  return net;
}

}  // namespace ppo
