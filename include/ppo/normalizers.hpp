/// \file
/// Running mean and variance (parallel merge) for observation and value normalisation, and the
/// running return scale for reward scaling.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <string>

#include <ppo/error.hpp>

namespace ppo {

/// Running per-feature mean and (population) variance in double precision. Batches are merged with
/// Chan et al.'s parallel formula, so merging statistics of parts equals the statistics of the whole.
class RunningMeanStd {
 public:
  RunningMeanStd() = default;
  /// Statistics of \p dim features: mean 0, variance 1, count 0.
  explicit RunningMeanStd(Eigen::Index dim) { reset(dim); }
  /// Resets to mean 0, variance 1, count 0.
  void reset(Eigen::Index dim) {
    mean_.setZero(dim);
    var_.setOnes(dim);
    m2_.setZero(dim);
    count_ = 0;
  }
  /// Feature count.
  Eigen::Index dim() const { return mean_.size(); }
  /// Adds the columns of \p x (dim × n).
  template <class Derived>
  void update(const Eigen::MatrixBase<Derived>& x) {
    if (x.rows() != dim()) throw Error("RunningMeanStd: batch has " + std::to_string(x.rows()) +
                                       " features, expected " + std::to_string(dim()));
    const double n = static_cast<double>(x.cols());
    if (n == 0) return;
    Eigen::VectorXd bm = x.template cast<double>().rowwise().mean();
    Eigen::VectorXd bm2 = (x.template cast<double>().colwise() - bm).array().square().rowwise().sum();
    merge(bm, bm2, n);
  }
  /// Merges statistics gathered elsewhere (parallel workers).
  void merge(const RunningMeanStd& o) {
    if (o.dim() != dim()) throw Error("RunningMeanStd: cannot merge statistics of different widths");
    merge(o.mean_, o.m2_, o.count_);
  }
  /// Merges the moments of a batch: its means, its sums of squared deviations from them (M₂) and
  /// its sample count \p n (nothing happens for n ≤ 0).
  void merge_moments(const Eigen::VectorXd& batch_mean, const Eigen::VectorXd& batch_m2, double n) {
    if (batch_mean.size() != dim() || batch_m2.size() != dim())
      throw Error("RunningMeanStd: moments have " + std::to_string(batch_mean.size()) + "/" +
                  std::to_string(batch_m2.size()) + " features, expected " + std::to_string(dim()));
    merge(batch_mean, batch_m2, n);
  }
  /// Adds one column \p x without temporaries (hot loops).
  template <class Derived>
  void update_one(const Eigen::MatrixBase<Derived>& x) {
    count_ += 1.0;
    for (Eigen::Index i = 0; i < dim(); ++i) {
      const double d = static_cast<double>(x(i)) - mean_(i);
      mean_(i) += d / count_;
      m2_(i) += d * (static_cast<double>(x(i)) - mean_(i));
      var_(i) = m2_(i) / count_;
    }
  }
  /// Writes (x − mean)/√(var + ε) clipped to ±\p clip into \p out (clip ≤ 0: no clipping).
  template <class In, class Out>
  void normalize(const Eigen::MatrixBase<In>& x, Eigen::MatrixBase<Out>& out, double clip, double eps = 1e-8) const {
    using T = typename Out::Scalar;
    for (Eigen::Index b = 0; b < x.cols(); ++b)
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        double v = (static_cast<double>(x(i, b)) - mean_(i)) / std::sqrt(var_(i) + eps);
        if (clip > 0) v = std::min(std::max(v, -clip), clip);
        out(i, b) = static_cast<T>(v);
      }
  }
  /// Means.
  const Eigen::VectorXd& mean() const { return mean_; }
  /// Population variances.
  const Eigen::VectorXd& var() const { return var_; }
  /// Samples seen.
  double count() const { return count_; }
  /// Restores statistics (from a checkpoint); variances must be non-negative and finite.
  void set(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, double count) {
    if (mean.size() != var.size() || !mean.allFinite() || !var.allFinite() || (var.array() < 0).any() ||
        !(count >= 0))
      throw Error("RunningMeanStd: invalid statistics (sizes, non-finite values, negative variance or count)");
    mean_ = mean, var_ = var, count_ = count;
    m2_ = var_ * count_;
  }

 private:
  void merge(const Eigen::VectorXd& bm, const Eigen::VectorXd& bm2, double n) {
    if (n <= 0) return;
    const double total = count_ + n;
    const Eigen::VectorXd delta = bm - mean_;
    mean_ += delta * (n / total);
    m2_ += bm2 + delta.cwiseAbs2() * (count_ * n / total);
    count_ = total;
    var_ = m2_ / count_;
  }
  Eigen::VectorXd mean_, var_, m2_;
  double count_ = 0;
};

}  // namespace ppo
