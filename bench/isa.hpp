// Every benchmark binary reports the instruction set it was compiled for (the "isa" line of its
// context header), so a figure is read beside the build that produced it.
#pragma once

#include <benchmark/benchmark.h>

namespace fabrics::bench {

/// The widest x86 vector extension the translation unit was compiled for.
inline const char* compiled_isa() {
#if defined(__AVX512F__)
  return "AVX-512F (+AVX2, FMA)";
#elif defined(__AVX2__) && defined(__FMA__)
  return "AVX2 + FMA";
#elif defined(__AVX__)
  return "AVX";
#elif defined(__SSE2__)
  return "SSE2 (portable x86-64)";
#else
  return "no x86 vector extension";
#endif
}

/// Registers the context line before the benchmarks run.
[[maybe_unused]] static const bool kIsaContext = (benchmark::AddCustomContext("isa", compiled_isa()), true);

}  // namespace fabrics::bench
