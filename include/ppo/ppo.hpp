/// \file
/// Header-only PPO (Eigen only; knows nothing of fabrics). Umbrella of include/ppo:
/// nn (layers, networks), distributions, losses (GAE, surrogate, value), optim (Adam, clipping,
/// schedules), normalizers, serialization (safetensors), actor_critic, algorithm (the trainer),
/// policy (deployment), thread_pool, rng.
#pragma once

#include <ppo/actor_critic.hpp>
#include <ppo/algorithm.hpp>
#include <ppo/distributions.hpp>
#include <ppo/error.hpp>
#include <ppo/losses.hpp>
#include <ppo/nn.hpp>
#include <ppo/normalizers.hpp>
#include <ppo/optim.hpp>
#include <ppo/policy.hpp>
#include <ppo/rng.hpp>
#include <ppo/serialization.hpp>
#include <ppo/thread_pool.hpp>

namespace ppo {
/// The version of the ppo library (released with fabrics).
inline constexpr const char* kVersion = "0.1.0";
}  // namespace ppo
