// Every benchmark binary reports the instruction set it was compiled for (the "isa" line of its
// context header), so a figure is read beside the build that produced it.
#pragma once

#include <fabrics/version.hpp>

#include <benchmark/benchmark.h>

namespace fabrics::bench {

/// The widest x86 vector extension the translation unit was compiled for (FABRICS_COMPILED_ISA,
/// expanded here, with internal linkage: each benchmark translation unit its own).
static inline const char* compiled_isa() { return FABRICS_COMPILED_ISA; }

/// Registers the context line before the benchmarks run.
[[maybe_unused]] static const bool kIsaContext = (benchmark::AddCustomContext("isa", compiled_isa()), true);

}  // namespace fabrics::bench

