/// \file
/// Library version.
#pragma once

/// Major version of fabrics.
#define FABRICS_VERSION_MAJOR 0
/// Minor version of fabrics.
#define FABRICS_VERSION_MINOR 1
/// Patch version of fabrics.
#define FABRICS_VERSION_PATCH 0

namespace fabrics {
/// The version as "major.minor.patch".
inline constexpr const char* kVersion = "0.1.0";
}  // namespace fabrics
