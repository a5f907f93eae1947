// The benchmarks that step the fabric also report which instruction set its pair kernels run on
// (the "fabric kernels" line of the context header): a portable build dispatches to the widest the
// CPU runs (fabrics/core/simd.hpp), so the build's own "isa" line does not say it.
#pragma once

#include <fabrics/core/simd.hpp>

#include <benchmark/benchmark.h>

namespace fabrics::bench {

/// Registers the "fabric kernels" context line before the benchmarks run.
[[maybe_unused]] static const bool kKernelsContext = (benchmark::AddCustomContext("fabric kernels", simd_name(simd_kernels())), true);

}  // namespace fabrics::bench
