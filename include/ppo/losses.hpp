/// \file
/// The pieces of the PPO update, each a function a test can call alone: generalised advantage
/// estimation with separate terminated/truncated flags, the clipped surrogate, the clipped value
/// loss and the bounds loss, with their hand-written gradients.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <ppo/distributions.hpp>
#include <ppo/error.hpp>

namespace ppo {

/// Generalised advantage estimation (Schulman et al. 2016) over a T × E rollout stored step-major
/// (element t·E + e). \p next_values[t·E+e] is V of the state reached by step t: for a truncated
/// step the value of the *final* observation (bootstrapping at truncation), ignored for a
/// terminated step (its return ends there). Writes advantages and returns (= advantage + value).
/// δₜ = rₜ + γ(1 − termₜ)V'ₜ − Vₜ;  Âₜ = δₜ + γλ(1 − doneₜ)Âₜ₊₁, doneₜ = termₜ ∨ truncₜ.
template <class S>
void gae(const S* rewards, const S* values, const S* next_values, const std::uint8_t* terminated,
         const std::uint8_t* truncated, Eigen::Index T, Eigen::Index E, S gamma, S lambda, S* advantages,
         S* returns) {
  for (Eigen::Index e = 0; e < E; ++e) {
    S next_adv = 0;
    for (Eigen::Index t = T; t-- > 0;) {
      const Eigen::Index k = t * E + e;
      const S keep = terminated[k] ? S(0) : S(1);
      const S cont = (terminated[k] || truncated[k]) ? S(0) : S(1);
      const S delta = rewards[k] + gamma * keep * next_values[k] - values[k];
      next_adv = delta + gamma * lambda * cont * next_adv;
      advantages[k] = next_adv;
      returns[k] = next_adv + values[k];
    }
  }
}

/// Coefficients of the PPO loss L = L_clip + c_v·L_V − c_ent·H + c_b·L_bounds.
struct LossCoefficients {
  double clip = 0.2;           ///< Surrogate clip ε (thesis Table 3.6; rl-games e_clip).
  bool clip_value = true;      ///< Clip the value loss around the old values (rl-games clip_value).
  double value_clip = 0.2;     ///< Its ε (rl-games reuses e_clip).
  double value_coef = 1.0;     ///< c_v on ½·max((V − R)², (V_clip − R)²).
  double entropy_coef = 0.0;   ///< c_ent (rl-games IsaacGym configs: 0).
  double bounds_coef = 0.0;    ///< c_b; rl-games uses 1e-4 with a soft bound of 1.1.
  double soft_bound = 1.1;     ///< |μ| beyond which the bounds loss acts.
};

/// Statistics of one loss evaluation (means over the minibatch; sums when accumulated over shards).
struct LossStats {
  double policy_loss = 0;    ///< Clipped surrogate (to minimise).
  double value_loss = 0;     ///< ½·max((V − R)², (V_clip − R)²).
  double bounds_loss = 0;    ///< Bounds loss.
  double approx_kl = 0;      ///< E[(r − 1) − log r] (unbiased, non-negative KL estimate).
  double clip_fraction = 0;  ///< Fraction of samples with |r − 1| > ε.
  /// Adds \p o (for reductions over shards).
  LossStats& operator+=(const LossStats& o) {
    policy_loss += o.policy_loss, value_loss += o.value_loss, bounds_loss += o.bounds_loss;
    approx_kl += o.approx_kl, clip_fraction += o.clip_fraction;
    return *this;
  }
};

/// Surrogate, value and bounds loss over the columns of one shard, each divided by \p total (the
/// minibatch size, so shards add up to the minibatch mean). Assigns ∂L/∂μ (act × n) and ∂L/∂V
/// (n), and adds ∂L/∂(raw log σ) to \p dlog_std. The entropy term is state-independent and is
/// left to the caller (∂(−c·H)/∂log σ = −c inside the clamp).
template <class S, class Raw, class G>
LossStats ppo_loss(const DiagGaussian<S>& dist, const LossCoefficients& c,
                   const typename DiagGaussian<S>::CRef& mean, const Eigen::MatrixBase<Raw>& raw_log_std,
                   const typename DiagGaussian<S>::CRowRef& value,
                   const typename DiagGaussian<S>::CRef& action, const S* old_log_prob, const S* advantage,
                   const S* ret, const S* old_value, Eigen::Index total, typename DiagGaussian<S>::MRef dmean,
                   typename DiagGaussian<S>::RowRef dvalue, Eigen::MatrixBase<G>& dlog_std,
                   typename DiagGaussian<S>::RowRef work) {
  const Eigen::Index n = mean.cols();
  const S inv_total = S(1) / static_cast<S>(total);
  LossStats st;
  dist.log_prob(mean, raw_log_std, action, work);
  // work(b) ← ∂L/∂log π_b; then reused by log_prob_backward as the weight.
  for (Eigen::Index b = 0; b < n; ++b) {
    const S log_ratio = work(b) - old_log_prob[b];
    const S r = std::exp(log_ratio);
    const S a = advantage[b];
    const S rc = std::min(std::max(r, S(1 - c.clip)), S(1 + c.clip));
    const S unclipped = -a * r, clipped = -a * rc;
    st.policy_loss += std::max(unclipped, clipped);
    st.approx_kl += (r - S(1)) - log_ratio;
    st.clip_fraction += std::abs(r - S(1)) > S(c.clip) ? 1.0 : 0.0;
    work(b) = unclipped >= clipped ? -a * r * inv_total : S(0);
  }
  dist.log_prob_backward(mean, raw_log_std, action, work, dmean, dlog_std);
  for (Eigen::Index b = 0; b < n; ++b) {
    const S v = value(b), R = ret[b];
    S g = v - R;
    S l = S(0.5) * g * g;
    if (c.clip_value) {
      const S dv = v - old_value[b];
      const S vc = old_value[b] + std::min(std::max(dv, S(-c.value_clip)), S(c.value_clip));
      const S lc = S(0.5) * (vc - R) * (vc - R);
      if (lc > l) {
        l = lc;
        g = std::abs(dv) < S(c.value_clip) ? vc - R : S(0);
      }
    }
    st.value_loss += l;
    dvalue(b) = S(c.value_coef) * g * inv_total;
  }
  if (c.bounds_coef > 0) {
    for (Eigen::Index b = 0; b < n; ++b)
      for (Eigen::Index i = 0; i < mean.rows(); ++i) {
        const S hi = std::max(mean(i, b) - S(c.soft_bound), S(0));
        const S lo = std::min(mean(i, b) + S(c.soft_bound), S(0));
        st.bounds_loss += hi * hi + lo * lo;
        dmean(i, b) += S(c.bounds_coef) * S(2) * (hi + lo) * inv_total;
      }
  }
  st.policy_loss *= inv_total, st.value_loss *= inv_total, st.bounds_loss *= inv_total;
  st.approx_kl *= inv_total, st.clip_fraction *= inv_total;
  return st;
}

/// Explained variance 1 − Var[R − V]/Var[R] of \p n predictions (1: perfect, ≤ 0: no better than
/// the mean); 0 where the returns have no variance.
template <class S>
double explained_variance(const S* value, const S* ret, Eigen::Index n) {
  if (n < 2) return 0.0;
  double mr = 0, md = 0;
  for (Eigen::Index i = 0; i < n; ++i) mr += ret[i], md += ret[i] - value[i];
  mr /= n, md /= n;
  double vr = 0, vd = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    vr += (ret[i] - mr) * (ret[i] - mr);
    vd += (ret[i] - value[i] - md) * (ret[i] - value[i] - md);
  }
  return vr > 0 ? 1.0 - vd / vr : 0.0;
}

}  // namespace ppo
