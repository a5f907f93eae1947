/// \file
/// Header-only PPO (Eigen only; knows nothing of fabrics). This header is the umbrella of
/// include/ppo; the networks, optimizer and algorithm arrive with their own headers.
#pragma once

#include <ppo/error.hpp>

namespace ppo {
/// The version of the ppo library (released with fabrics).
inline constexpr const char* kVersion = "0.1.0";
}  // namespace ppo
