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

/// The widest x86 vector extension the including translation unit is compiled for, as a string
/// literal (e.g. "AVX2 + FMA"). A macro, not an inline function or constant: translation units
/// built with different -m flags each get their own value, with no ODR hazard. The benchmarks
/// print it beside every figure; the Python module reports it in build_info().
#if defined(__AVX512F__)
#define FABRICS_COMPILED_ISA "AVX-512F (+AVX2, FMA)"
#elif defined(__AVX2__) && defined(__FMA__)
#define FABRICS_COMPILED_ISA "AVX2 + FMA"
#elif defined(__AVX__)
#define FABRICS_COMPILED_ISA "AVX"
#elif defined(__SSE2__)
#define FABRICS_COMPILED_ISA "SSE2 (portable x86-64)"
#else
#define FABRICS_COMPILED_ISA "no x86 vector extension"
#endif
