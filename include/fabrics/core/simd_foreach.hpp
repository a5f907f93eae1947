/// \file
/// Compiles the kernel file named by FABRICS_SIMD_KERNELS once per instruction set of the build
/// (core/simd.hpp): into fabrics::internal::simd_sse2, simd_avx2 and simd_avx512 from the build's
/// own set upward (only the build's own where FABRICS_SIMD_DISPATCH is 0), each wider set under its
/// target pragma, with FABRICS_LANES the set's doubles per packet (0: simd_generic, Eigen's
/// packets). No include guard: each header with kernels includes it once, right after defining
/// FABRICS_SIMD_KERNELS; the kernel files include nothing themselves.
// NOLINT(build/header_guard)
#include <fabrics/core/simd.hpp>

#if !defined(FABRICS_SIMD_KERNELS)
#error "define FABRICS_SIMD_KERNELS to the kernel file before including fabrics/core/simd_foreach.hpp"
#endif

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"  // packet types as template arguments
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"  // a wider set's packets passed between its own inline functions
#endif
#endif

#if FABRICS_SIMD_BASE == 0
namespace fabrics::internal::simd_generic {
#define FABRICS_LANES 0
#include FABRICS_SIMD_KERNELS
#undef FABRICS_LANES
}  // namespace fabrics::internal::simd_generic
#else
#if FABRICS_SIMD_HAS_SSE2
namespace fabrics::internal::simd_sse2 {
#define FABRICS_LANES 2
#include FABRICS_SIMD_KERNELS
#undef FABRICS_LANES
}  // namespace fabrics::internal::simd_sse2
#endif
#if FABRICS_SIMD_HAS_AVX2
FABRICS_TARGET_AVX2_BEGIN
namespace fabrics::internal::simd_avx2 {
#define FABRICS_LANES 4
#include FABRICS_SIMD_KERNELS
#undef FABRICS_LANES
}  // namespace fabrics::internal::simd_avx2
FABRICS_TARGET_END
#endif
#if FABRICS_SIMD_HAS_AVX512
FABRICS_TARGET_AVX512_BEGIN
namespace fabrics::internal::simd_avx512 {
#define FABRICS_LANES 8
#include FABRICS_SIMD_KERNELS
#undef FABRICS_LANES
}  // namespace fabrics::internal::simd_avx512
FABRICS_TARGET_END
#endif
#endif

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#undef FABRICS_SIMD_KERNELS
