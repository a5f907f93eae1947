/// \file
/// The classic pendulum swing-up (Gymnasium Pendulum-v1 dynamics), as a ready environment for tests,
/// benchmarks and the README example. SI units: rad, rad/s, N·m, s.
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <ppo/algorithm.hpp>
#include <ppo/rng.hpp>

namespace ppo::envs {

/// Pendulum: g 10, m = l = 1, dt 0.05, |θ̇| ≤ 8, |u| ≤ 2, 200-step episodes (truncated),
/// θ₀ ~ U[−π, π], θ̇₀ ~ U[−1, 1]; reward −(θ² + 0.1θ̇² + 0.001u²) with θ wrapped to [−π, π);
/// observation (cos θ, sin θ, θ̇); the action is clipped to ±2 before use.
class Pendulum {
 public:
  double g = 10.0, m = 1.0, l = 1.0, dt = 0.05, max_speed = 8.0, max_torque = 2.0;  ///< Parameters.
  int max_steps = 200;  ///< Episode length.

  /// Observation width (3).
  Index obs_dim() const { return 3; }
  /// Action width (1).
  Index act_dim() const { return 1; }
  /// Starts an episode from a state drawn with \p seed.
  Eigen::VectorXf reset(std::uint64_t seed) {
    Rng rng(seed);
    th_ = rng.uniform(-M_PI, M_PI);
    thdot_ = rng.uniform(-1.0, 1.0);
    t_ = 0;
    return observation();
  }
  /// Applies torque action(0) (clipped) for dt.
  StepResult step(const Eigen::VectorXf& action) {
    const double u = std::clamp(static_cast<double>(action(0)), -max_torque, max_torque);
    const double th = std::remainder(th_, 2.0 * M_PI);  // wrapped to [−π, π]
    const double cost = th * th + 0.1 * thdot_ * thdot_ + 0.001 * u * u;
    thdot_ = std::clamp(thdot_ + (3.0 * g / (2.0 * l) * std::sin(th_) + 3.0 / (m * l * l) * u) * dt, -max_speed, max_speed);
    th_ += thdot_ * dt;
    ++t_;
    StepResult r;
    r.observation = observation();
    r.reward = static_cast<float>(-cost);
    r.truncated = t_ >= max_steps;
    return r;
  }
  /// Angle (rad, unwrapped) and rate (rad/s).
  double angle() const { return th_; }
  /// Angular rate (rad/s).
  double rate() const { return thdot_; }

 private:
  Eigen::VectorXf observation() const {
    Eigen::VectorXf o(3);
    o << static_cast<float>(std::cos(th_)), static_cast<float>(std::sin(th_)), static_cast<float>(thdot_);
    return o;
  }
  double th_ = 0, thdot_ = 0;
  int t_ = 0;
};

/// Mean undiscounted return of \p act_fn(obs) → action over \p episodes Pendulum episodes seeded
/// from \p seed (evaluation of a deterministic policy).
template <class ActFn>
double evaluate_pendulum(ActFn&& act_fn, int episodes, std::uint64_t seed) {
  double total = 0;
  Pendulum env;
  for (int ep = 0; ep < episodes; ++ep) {
    Eigen::VectorXf obs = env.reset(derive_seed(seed, static_cast<std::uint64_t>(ep)));
    for (;;) {
      const StepResult r = env.step(act_fn(obs));
      total += r.reward;
      obs = r.observation;
      if (r.terminated || r.truncated) break;
    }
  }
  return total / episodes;
}

}  // namespace ppo::envs
