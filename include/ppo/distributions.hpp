/// \file
/// Diagonal Gaussian policy distribution with a state-independent, clamped log standard deviation.
/// Actions are the *unclipped* samples; log-probabilities and entropy refer to them (an environment
/// may clip what it applies).
#pragma once

#include <Eigen/Dense>

#include <cmath>

#include <ppo/error.hpp>
#include <ppo/rng.hpp>

namespace ppo {

/// ½·log(2π).
inline constexpr double kHalfLog2Pi = 0.91893853320467274178;

/// A diagonal Gaussian N(μ, diag(σ²)), σ = exp(clamp(log_std, min, max)).
template <class S>
struct DiagGaussian {
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;                       ///< Per-dimension vector.
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;          ///< act_dim × batch.
  using CRef = Eigen::Ref<const Mat, 0, Eigen::OuterStride<>>;           ///< Read-only batch view.
  using MRef = Eigen::Ref<Mat, 0, Eigen::OuterStride<>>;                 ///< Writable batch view.
  using Row = Eigen::Matrix<S, 1, Eigen::Dynamic>;                       ///< One value per sample.
  using CRowRef = Eigen::Ref<const Row, 0, Eigen::InnerStride<>>;        ///< Read-only strided row.
  using RowRef = Eigen::Ref<Row, 0, Eigen::InnerStride<>>;               ///< Writable strided row.

  S log_std_min = S(-5);  ///< Lower clamp of log σ (σ ≥ 6.7e-3).
  S log_std_max = S(2);   ///< Upper clamp of log σ (σ ≤ 7.4).

  /// The clamped log σ of raw parameters \p raw.
  S clamped(S raw) const { return std::min(std::max(raw, log_std_min), log_std_max); }
  /// True where the clamp is inactive (the gradient passes).
  bool passes(S raw) const { return raw > log_std_min && raw < log_std_max; }

  /// log π(a | μ) for every column: Σᵢ −½zᵢ² − log σᵢ − ½log 2π, z = (a − μ)/σ.
  template <class Raw, class Out>
  void log_prob(const CRef& mean, const Eigen::MatrixBase<Raw>& raw, const CRef& action,
                Eigen::MatrixBase<Out>& out) const {
    for (Eigen::Index b = 0; b < mean.cols(); ++b) {
      S lp = 0;
      for (Eigen::Index i = 0; i < mean.rows(); ++i) {
        const S ls = clamped(raw(i));
        const S z = (action(i, b) - mean(i, b)) * std::exp(-ls);
        lp += S(-0.5) * z * z - ls - S(kHalfLog2Pi);
      }
      out(b) = lp;
    }
  }

  /// Entropy Σᵢ ½ + ½log 2π + log σᵢ (the same for every state).
  template <class Raw>
  S entropy(const Eigen::MatrixBase<Raw>& raw) const {
    S h = 0;
    for (Eigen::Index i = 0; i < raw.size(); ++i) h += S(0.5 + kHalfLog2Pi) + clamped(raw(i));
    return h;
  }

  /// Gradients of Σ_b w_b·log π(a_b | μ_b): assigns ∂/∂μ to \p dmean and *adds* ∂/∂(raw log σ) to
  /// \p dlog_std (zero where the clamp is active).
  template <class Raw, class W, class G>
  void log_prob_backward(const CRef& mean, const Eigen::MatrixBase<Raw>& raw, const CRef& action,
                         const Eigen::MatrixBase<W>& weight, MRef dmean, Eigen::MatrixBase<G>& dlog_std) const {
    for (Eigen::Index i = 0; i < mean.rows(); ++i) {
      const S ls = clamped(raw(i));
      const S inv = std::exp(-ls);
      const bool pass = passes(raw(i));
      S acc = 0;
      for (Eigen::Index b = 0; b < mean.cols(); ++b) {
        const S z = (action(i, b) - mean(i, b)) * inv;
        dmean(i, b) = weight(b) * z * inv;
        acc += weight(b) * (z * z - S(1));
      }
      if (pass) dlog_std(i) += acc;
    }
  }

  /// Samples a = μ + σ·ε, ε ~ N(0, I) from \p rng, for one column.
  template <class M, class Raw, class A>
  void sample(const Eigen::MatrixBase<M>& mean, const Eigen::MatrixBase<Raw>& raw, Rng& rng,
              Eigen::MatrixBase<A>& action) const {
    for (Eigen::Index i = 0; i < mean.size(); ++i)
      action(i) = mean(i) + std::exp(clamped(raw(i))) * static_cast<S>(rng.normal());
  }
};

}  // namespace ppo
