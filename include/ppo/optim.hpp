/// \file
/// Adam over a flat parameter vector, global gradient-norm clipping and learning-rate schedules.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <ppo/error.hpp>

namespace ppo {

/// Adam (Kingma & Ba 2015) with PyTorch's bias correction: p ← p − lr·m̂/(√v̂ + ε).
template <class S>
class Adam {
 public:
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;  ///< Flat vector.
  double beta1 = 0.9;    ///< First-moment decay (PyTorch default).
  double beta2 = 0.999;  ///< Second-moment decay (PyTorch default).
  double eps = 1e-8;     ///< Denominator guard (PyTorch default).

  Adam() = default;
  /// Moments for \p n parameters, zeroed.
  explicit Adam(Eigen::Index n) { resize(n); }
  /// Resets the moments for \p n parameters.
  void resize(Eigen::Index n) {
    m_.setZero(n);
    v_.setZero(n);
    step_ = 0;
  }
  /// One step on \p params with gradient \p grad at learning rate \p lr.
  void step(Eigen::Ref<Vec> params, const Eigen::Ref<const Vec>& grad, double lr) {
    if (params.size() != m_.size() || grad.size() != m_.size())
      throw Error("Adam: " + std::to_string(params.size()) + " parameters and " + std::to_string(grad.size()) +
                  " gradients for moments of size " + std::to_string(m_.size()));
    ++step_;
    const S b1 = S(beta1), b2 = S(beta2);
    const S c1 = S(1.0 - std::pow(beta1, static_cast<double>(step_)));
    const S c2 = S(1.0 - std::pow(beta2, static_cast<double>(step_)));
    const S step_size = S(lr) / c1, inv_sqrt_c2 = S(1) / std::sqrt(c2);
    m_.array() = b1 * m_.array() + (S(1) - b1) * grad.array();
    v_.array() = b2 * v_.array() + (S(1) - b2) * grad.array().square();
    params.array() -= step_size * m_.array() / (v_.array().sqrt() * inv_sqrt_c2 + S(eps));
  }
  /// First moments.
  Vec& m() { return m_; }
  /// Second moments.
  Vec& v() { return v_; }
  /// Steps taken.
  std::int64_t& steps() { return step_; }
  /// First moments (read-only).
  const Vec& m() const { return m_; }
  /// Second moments (read-only).
  const Vec& v() const { return v_; }
  /// Steps taken (read-only).
  std::int64_t steps() const { return step_; }

 private:
  Vec m_, v_;
  std::int64_t step_ = 0;
};

/// Scales \p grad so that its Euclidean norm is at most \p max_norm (as torch.nn.utils.clip_grad_norm_:
/// factor max_norm/(norm + 1e-6) when below 1); returns the norm before clipping. A non-finite norm
/// throws: a NaN gradient must never reach the parameters.
template <class Derived>
double clip_grad_norm(Eigen::MatrixBase<Derived>& grad, double max_norm) {
  const double norm = static_cast<double>(grad.norm());
  if (!std::isfinite(norm)) throw Error("clip_grad_norm: the gradient is not finite (NaN or Inf)");
  if (max_norm > 0) {
    const double f = max_norm / (norm + 1e-6);
    if (f < 1) grad *= static_cast<typename Derived::Scalar>(f);
  }
  return norm;
}

/// Learning-rate schedules.
enum class LrSchedule {
  kConstant,    ///< lr stays at its initial value.
  kLinear,      ///< lr decays linearly to 0 over the planned updates.
  kAdaptiveKl,  ///< rl-games: after a minibatch, KL > 2·target → lr/1.5; KL < target/2 → lr·1.5.
};

/// The learning rate as a schedule moves it.
struct LrScheduler {
  LrSchedule kind = LrSchedule::kAdaptiveKl;  ///< The schedule.
  double initial = 5e-4;                      ///< Initial lr (thesis Table 3.6).
  double kl_target = 0.008;                   ///< rl-games kl_threshold of its IsaacGym configs.
  double min_lr = 1e-6;                       ///< Floor of the adaptive schedule (rl-games).
  double max_lr = 1e-2;                       ///< Ceiling of the adaptive schedule (rl-games).
  double lr = 5e-4;                           ///< Current learning rate.

  /// Linear schedule: lr at update \p update of \p total.
  void on_update(std::int64_t update, std::int64_t total) {
    if (kind == LrSchedule::kLinear && total > 0)
      lr = initial * std::max(0.0, 1.0 - static_cast<double>(update) / static_cast<double>(total));
  }
  /// Adaptive schedule: reacts to the KL estimate \p kl of the last minibatch.
  void on_minibatch(double kl) {
    if (kind != LrSchedule::kAdaptiveKl) return;
    if (kl > 2.0 * kl_target) lr = std::max(lr / 1.5, min_lr);
    else if (kl < 0.5 * kl_target) lr = std::min(lr * 1.5, max_lr);
  }
};

}  // namespace ppo
