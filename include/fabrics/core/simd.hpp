/// \file
/// The lanes the batched kernels run on, and which instruction set runs them.
///
/// The pair kernels (barrier scalars, box and self pair passes, row fills, pullbacks, the guard's
/// screen) are written once over a lane type L and a namespace `ep` of packet operations named as
/// Eigen's (padd, pmul, pcmp_lt, pselect, …; masks are all-ones lanes, selections bitwise). Each
/// kernel file is compiled once per instruction set into an ISA-named namespace,
/// `fabrics::internal::simd_sse2` (2 lanes), `simd_avx2` (4 lanes, AVX2 + FMA) and `simd_avx512`
/// (8 lanes, AVX-512 F/DQ/VL), from the translation unit's own instruction set upward: the wider
/// sets are compiled under the compiler's target pragma, so a portable build (plain x86-64) carries
/// all three, and an AVX-512 build only its own. A call site dispatches with FABRICS_SIMD_CALL to
/// the widest set the CPU runs (simd_level(): CPUID with the OS's register support, read once).
/// So a portable binary steps the fabric at the pace of the machine it runs on, and no type,
/// constant or inline function changes meaning between translation units built with different
/// flags (every set keeps its own names; the padded layouts are 8 doubles on every set).
///
/// Off x86-64, with a compiler other than GCC or Clang, or where FABRICS_NO_SIMD_DISPATCH is
/// defined, only the build's own set is compiled (elsewhere than x86-64: `simd_generic`, over
/// Eigen's packets) and called directly. The environment variable FABRICS_SIMD (sse2, avx2 or
/// avx512) caps the set a process dispatches to, e.g. to compare them on one machine.
#pragma once

#include <fabrics/core/types.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

#if (defined(__x86_64__) || defined(_M_X64)) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
/// The build's own instruction set: 3 AVX-512 (F, DQ, VL), 2 AVX2 + FMA, 1 SSE2.
#if defined(__AVX512F__) && defined(__AVX512DQ__) && defined(__AVX512VL__)
#define FABRICS_SIMD_BASE 3
#elif defined(__AVX2__) && defined(__FMA__)
#define FABRICS_SIMD_BASE 2
#else
#define FABRICS_SIMD_BASE 1
#endif
#if !defined(FABRICS_NO_SIMD_DISPATCH) && FABRICS_SIMD_BASE < 3
#define FABRICS_SIMD_DISPATCH 1  ///< wider sets than the build's are compiled and chosen at run time
#else
#define FABRICS_SIMD_DISPATCH 0
#endif
#else
#define FABRICS_SIMD_BASE 0  // not x86-64 with GCC or Clang: Eigen's packets, no dispatch
#define FABRICS_SIMD_DISPATCH 0
#endif
/// Which kernel sets this translation unit compiles (1) or not (0).
#define FABRICS_SIMD_HAS_SSE2 (FABRICS_SIMD_BASE == 1)
#define FABRICS_SIMD_HAS_AVX2 (FABRICS_SIMD_BASE == 2 || (FABRICS_SIMD_DISPATCH && FABRICS_SIMD_BASE == 1))
#define FABRICS_SIMD_HAS_AVX512 (FABRICS_SIMD_BASE == 3 || FABRICS_SIMD_DISPATCH)

// The target pragmas of the wider sets (GCC and Clang spell them differently).
#if defined(__clang__)
#define FABRICS_TARGET_AVX2_BEGIN _Pragma("clang attribute push(__attribute__((target(\"avx2,fma\"))), apply_to = function)")
#define FABRICS_TARGET_AVX512_BEGIN \
  _Pragma("clang attribute push(__attribute__((target(\"avx512f,avx512dq,avx512vl,avx2,fma\"))), apply_to = function)")
#define FABRICS_TARGET_END _Pragma("clang attribute pop")
#else
#define FABRICS_TARGET_AVX2_BEGIN _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,fma\")")
#define FABRICS_TARGET_AVX512_BEGIN _Pragma("GCC push_options") _Pragma("GCC target(\"avx512f,avx512dq,avx512vl,avx2,fma\")")
#define FABRICS_TARGET_END _Pragma("GCC pop_options")
#endif

namespace fabrics {

/// The instruction sets of the batched kernels (core/simd.hpp).
enum class SimdLevel : int {
  kGeneric = 0,  ///< not x86-64: Eigen's packets of the build
  kSse2 = 1,     ///< 2 doubles a packet
  kAvx2 = 2,     ///< 4 doubles a packet, with FMA
  kAvx512 = 3,   ///< 8 doubles a packet (AVX-512 F, DQ and VL)
};

/// The set's name: "generic", "SSE2", "AVX2+FMA" or "AVX-512".
inline const char* simd_name(SimdLevel level) {
  switch (level) {
    case SimdLevel::kSse2: return "SSE2";
    case SimdLevel::kAvx2: return "AVX2+FMA";
    case SimdLevel::kAvx512: return "AVX-512";
    default: return "generic";
  }
}

/// Doubles per stored Jacobian row of N joints in the batched kernels (PairBatch::padded): N
/// rounded up to a multiple of 4, the same on every instruction set.
template <int N>
constexpr int kPaddedLanes = (N + 3) / 4 * 4;

namespace internal {
/// The widest set this CPU and OS run (CPUID, with the OS's support of the wider registers),
/// capped by the environment variable FABRICS_SIMD. The same in every translation unit.
/// \throws Error if FABRICS_SIMD is set to anything but sse2, avx2 or avx512.
inline SimdLevel detect_simd_level() {
#if FABRICS_SIMD_BASE == 0
  return SimdLevel::kGeneric;
#else
  int level = 1;
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) level = 2;
  if (level == 2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
    level = 3;
  if (const char* cap = std::getenv("FABRICS_SIMD")) {
    const std::string c(cap);
    const int most = c == "sse2" ? 1 : c == "avx2" ? 2 : c == "avx512" ? 3 : 0;
    if (most == 0) throw Error("environment variable FABRICS_SIMD: '" + c + "' is not one of sse2, avx2, avx512");
    level = level < most ? level : most;
  }
  return static_cast<SimdLevel>(level);
#endif
}
}  // namespace internal

/// The widest instruction set the batched kernels may use in this process: what the CPU runs,
/// capped by FABRICS_SIMD (core/simd.hpp); read once. A translation unit built for a wider set
/// than this runs its own set (it could not run on this CPU otherwise); see simd_kernels().
inline SimdLevel simd_level() {
  static const SimdLevel level = internal::detect_simd_level();
  return level;
}

/// The set the batched kernels of this translation unit run on: simd_level(), but at least the
/// build's own set and at most the widest compiled one. Internal linkage (static): the answer
/// depends on the flags of the translation unit that asks, so each has its own copy rather than
/// one inline function with two meanings.
static inline SimdLevel simd_kernels() {
#if FABRICS_SIMD_DISPATCH
  return simd_level() < static_cast<SimdLevel>(FABRICS_SIMD_BASE) ? static_cast<SimdLevel>(FABRICS_SIMD_BASE) : simd_level();
#else
  return static_cast<SimdLevel>(FABRICS_SIMD_BASE);
#endif
}

namespace internal {

#if FABRICS_SIMD_BASE > 0
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif
#endif

/// Packet operations on single doubles with the vector sets' meaning (masks all-ones bit patterns,
/// selections bitwise): the kernels' tails and arrays shorter than a packet.
namespace lanes_scalar {
inline double bits_to_double(std::uint64_t u) {
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
inline std::uint64_t double_bits(double d) {
  std::uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}
inline double pzero(double) { return 0.0; }
inline double ptrue(double) { return bits_to_double(~std::uint64_t{0}); }
inline double padd(double a, double b) { return a + b; }
inline double psub(double a, double b) { return a - b; }
inline double pmul(double a, double b) { return a * b; }
inline double pdiv(double a, double b) { return a / b; }
inline double pmadd(double a, double b, double c) { return a * b + c; }
inline double pnegate(double a) { return -a; }
inline double pabs(double a) { return std::abs(a); }
inline double psqrt(double a) { return std::sqrt(a); }
inline double pmin(double a, double b) { return b < a ? b : a; }
inline double pmax(double a, double b) { return a < b ? b : a; }
inline double pand(double a, double b) { return bits_to_double(double_bits(a) & double_bits(b)); }
inline double por(double a, double b) { return bits_to_double(double_bits(a) | double_bits(b)); }
inline double pandnot(double a, double b) { return bits_to_double(double_bits(a) & ~double_bits(b)); }  ///< a and not b
inline double pcmp_lt(double a, double b) { return a < b ? ptrue(a) : 0.0; }
inline double pcmp_le(double a, double b) { return a <= b ? ptrue(a) : 0.0; }
inline double pselect(double m, double a, double b) { return por(pand(m, a), pandnot(b, m)); }
inline double predux(double a) { return a; }
inline double predux_min(double a) { return a; }
inline bool any_lane(double m) { return double_bits(m) != 0; }
}  // namespace lanes_scalar

/// Brings the single-double operations into a vector set's namespace (one overload set).
#define FABRICS_LANES_SCALAR_OPS                                                                                              \
  using lanes_scalar::pzero, lanes_scalar::ptrue, lanes_scalar::padd, lanes_scalar::psub, lanes_scalar::pmul, lanes_scalar::pdiv, \
      lanes_scalar::pmadd, lanes_scalar::pnegate, lanes_scalar::pabs, lanes_scalar::psqrt, lanes_scalar::pmin, lanes_scalar::pmax, \
      lanes_scalar::pand, lanes_scalar::por, lanes_scalar::pandnot, lanes_scalar::pcmp_lt, lanes_scalar::pcmp_le,                 \
      lanes_scalar::pselect, lanes_scalar::predux, lanes_scalar::predux_min, lanes_scalar::any_lane

/// L × L lanes (a tile transposed in registers).
template <class L, int n>
struct PacketBlock {
  L packet[n];  ///< the rows
};
/// Brings the single-double operations and the tile type into a vector set's namespace.
#define FABRICS_LANES_COMMON FABRICS_LANES_SCALAR_OPS; using internal::PacketBlock

/// SSE2: 2 doubles.
namespace lanes_sse2 {
FABRICS_LANES_COMMON;
using Packet = __m128d;
template <class L>
inline L pset1(double v) {
  if constexpr (std::is_same<L, double>::value) return v; else return _mm_set1_pd(v);
}
template <class L>
inline L plset(double a) {
  if constexpr (std::is_same<L, double>::value) return a; else return _mm_add_pd(_mm_set1_pd(a), _mm_setr_pd(0.0, 1.0));
}
template <class L>
inline L ploadu(const double* p) {
  if constexpr (std::is_same<L, double>::value) return *p; else return _mm_loadu_pd(p);
}
inline void pstoreu(double* p, double v) { *p = v; }
inline void pstoreu(double* p, Packet v) { _mm_storeu_pd(p, v); }
inline Packet pzero(Packet) { return _mm_setzero_pd(); }
inline Packet ptrue(Packet) { return _mm_castsi128_pd(_mm_set1_epi32(-1)); }
inline Packet padd(Packet a, Packet b) { return _mm_add_pd(a, b); }
inline Packet psub(Packet a, Packet b) { return _mm_sub_pd(a, b); }
inline Packet pmul(Packet a, Packet b) { return _mm_mul_pd(a, b); }
inline Packet pdiv(Packet a, Packet b) { return _mm_div_pd(a, b); }
inline Packet pmadd(Packet a, Packet b, Packet c) { return _mm_add_pd(_mm_mul_pd(a, b), c); }
inline Packet pnegate(Packet a) { return _mm_xor_pd(a, _mm_set1_pd(-0.0)); }
inline Packet pabs(Packet a) { return _mm_andnot_pd(_mm_set1_pd(-0.0), a); }
inline Packet psqrt(Packet a) { return _mm_sqrt_pd(a); }
inline Packet pmin(Packet a, Packet b) { return _mm_min_pd(b, a); }  // NaN in a kept, as Eigen's
inline Packet pmax(Packet a, Packet b) { return _mm_max_pd(b, a); }
inline Packet pand(Packet a, Packet b) { return _mm_and_pd(a, b); }
inline Packet por(Packet a, Packet b) { return _mm_or_pd(a, b); }
inline Packet pandnot(Packet a, Packet b) { return _mm_andnot_pd(b, a); }
inline Packet pcmp_lt(Packet a, Packet b) { return _mm_cmplt_pd(a, b); }
inline Packet pcmp_le(Packet a, Packet b) { return _mm_cmple_pd(a, b); }
inline Packet pselect(Packet m, Packet a, Packet b) { return _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b)); }
inline double predux(Packet a) { return _mm_cvtsd_f64(_mm_add_sd(a, _mm_unpackhi_pd(a, a))); }
inline double predux_min(Packet a) { return _mm_cvtsd_f64(_mm_min_sd(_mm_unpackhi_pd(a, a), a)); }
inline bool any_lane(Packet m) { return _mm_movemask_pd(m) != 0; }
inline void ptranspose(PacketBlock<Packet, 2>& b) {
  const Packet t = _mm_unpacklo_pd(b.packet[0], b.packet[1]);
  b.packet[1] = _mm_unpackhi_pd(b.packet[0], b.packet[1]);
  b.packet[0] = t;
}
/// 2ⁿ from t = n + 1.5·2⁵² (n an integer in [−1022, 0] in t's low mantissa bits), in 64-bit lanes.
inline Packet two_to_rounded(Packet t, Packet magic) {
  const __m128i n = _mm_sub_epi64(_mm_castpd_si128(t), _mm_castpd_si128(magic));
  return _mm_castsi128_pd(_mm_slli_epi64(_mm_add_epi64(n, _mm_set1_epi64x(1023)), 52));
}
}  // namespace lanes_sse2

FABRICS_TARGET_AVX2_BEGIN
/// AVX2 + FMA: 4 doubles.
namespace lanes_avx2 {
FABRICS_LANES_COMMON;
using Packet = __m256d;
template <class L>
inline L pset1(double v) {
  if constexpr (std::is_same<L, double>::value) return v; else return _mm256_set1_pd(v);
}
template <class L>
inline L plset(double a) {
  if constexpr (std::is_same<L, double>::value) return a; else return _mm256_add_pd(_mm256_set1_pd(a), _mm256_setr_pd(0.0, 1.0, 2.0, 3.0));
}
template <class L>
inline L ploadu(const double* p) {
  if constexpr (std::is_same<L, double>::value) return *p; else return _mm256_loadu_pd(p);
}
inline void pstoreu(double* p, double v) { *p = v; }
inline void pstoreu(double* p, Packet v) { _mm256_storeu_pd(p, v); }
inline Packet pzero(Packet) { return _mm256_setzero_pd(); }
inline Packet ptrue(Packet) { return _mm256_castsi256_pd(_mm256_set1_epi32(-1)); }
inline Packet padd(Packet a, Packet b) { return _mm256_add_pd(a, b); }
inline Packet psub(Packet a, Packet b) { return _mm256_sub_pd(a, b); }
inline Packet pmul(Packet a, Packet b) { return _mm256_mul_pd(a, b); }
inline Packet pdiv(Packet a, Packet b) { return _mm256_div_pd(a, b); }
inline Packet pmadd(Packet a, Packet b, Packet c) { return _mm256_fmadd_pd(a, b, c); }
inline Packet pnegate(Packet a) { return _mm256_xor_pd(a, _mm256_set1_pd(-0.0)); }
inline Packet pabs(Packet a) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), a); }
inline Packet psqrt(Packet a) { return _mm256_sqrt_pd(a); }
inline Packet pmin(Packet a, Packet b) { return _mm256_min_pd(b, a); }
inline Packet pmax(Packet a, Packet b) { return _mm256_max_pd(b, a); }
inline Packet pand(Packet a, Packet b) { return _mm256_and_pd(a, b); }
inline Packet por(Packet a, Packet b) { return _mm256_or_pd(a, b); }
inline Packet pandnot(Packet a, Packet b) { return _mm256_andnot_pd(b, a); }
inline Packet pcmp_lt(Packet a, Packet b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
inline Packet pcmp_le(Packet a, Packet b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
inline Packet pselect(Packet m, Packet a, Packet b) { return _mm256_or_pd(_mm256_and_pd(m, a), _mm256_andnot_pd(m, b)); }
inline double predux(Packet a) {
  const __m128d s = _mm_add_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd(a, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}
inline double predux_min(Packet a) {
  const __m128d s = _mm_min_pd(_mm256_extractf128_pd(a, 1), _mm256_castpd256_pd128(a));
  return _mm_cvtsd_f64(_mm_min_sd(_mm_unpackhi_pd(s, s), s));
}
inline bool any_lane(Packet m) { return _mm256_movemask_pd(m) != 0; }
inline void ptranspose(PacketBlock<Packet, 4>& b) {
  const Packet t0 = _mm256_unpacklo_pd(b.packet[0], b.packet[1]), t1 = _mm256_unpackhi_pd(b.packet[0], b.packet[1]);
  const Packet t2 = _mm256_unpacklo_pd(b.packet[2], b.packet[3]), t3 = _mm256_unpackhi_pd(b.packet[2], b.packet[3]);
  b.packet[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  b.packet[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  b.packet[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  b.packet[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}
/// 2ⁿ from t = n + 1.5·2⁵², as lanes_sse2's.
inline Packet two_to_rounded(Packet t, Packet magic) {
  const __m256i n = _mm256_sub_epi64(_mm256_castpd_si256(t), _mm256_castpd_si256(magic));
  return _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_add_epi64(n, _mm256_set1_epi64x(1023)), 52));
}
}  // namespace lanes_avx2
FABRICS_TARGET_END

FABRICS_TARGET_AVX512_BEGIN
/// AVX-512 (F, DQ, VL): 8 doubles.
namespace lanes_avx512 {
FABRICS_LANES_COMMON;
using Packet = __m512d;
// Every lane: the zero-masking forms with all lanes set are the plain instructions, and GCC 12's
// unmasked forms of these intrinsics pass an undefined source that -Wmaybe-uninitialized reports
// in users' builds.
constexpr __mmask8 kAll = 0xFF;
constexpr __mmask8 kAll4 = 0x0F;
inline Packet from_mask(__mmask8 m) { return _mm512_castsi512_pd(_mm512_movm_epi64(m)); }
template <class L>
inline L pset1(double v) {
  if constexpr (std::is_same<L, double>::value) return v; else return _mm512_set1_pd(v);
}
template <class L>
inline L plset(double a) {
  if constexpr (std::is_same<L, double>::value)
    return a;
  else
    return _mm512_add_pd(_mm512_set1_pd(a), _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0));
}
template <class L>
inline L ploadu(const double* p) {
  if constexpr (std::is_same<L, double>::value) return *p; else return _mm512_loadu_pd(p);
}
inline void pstoreu(double* p, double v) { *p = v; }
inline void pstoreu(double* p, Packet v) { _mm512_storeu_pd(p, v); }
inline Packet pzero(Packet) { return _mm512_setzero_pd(); }
inline Packet ptrue(Packet) { return _mm512_castsi512_pd(_mm512_set1_epi64(-1)); }
inline Packet padd(Packet a, Packet b) { return _mm512_add_pd(a, b); }
inline Packet psub(Packet a, Packet b) { return _mm512_sub_pd(a, b); }
inline Packet pmul(Packet a, Packet b) { return _mm512_mul_pd(a, b); }
inline Packet pdiv(Packet a, Packet b) { return _mm512_div_pd(a, b); }
inline Packet pmadd(Packet a, Packet b, Packet c) { return _mm512_fmadd_pd(a, b, c); }
inline Packet pnegate(Packet a) { return _mm512_xor_pd(a, _mm512_set1_pd(-0.0)); }
inline Packet pabs(Packet a) { return _mm512_andnot_pd(_mm512_set1_pd(-0.0), a); }
inline Packet psqrt(Packet a) { return _mm512_maskz_sqrt_pd(kAll, a); }
inline Packet pmin(Packet a, Packet b) { return _mm512_maskz_min_pd(kAll, b, a); }
inline Packet pmax(Packet a, Packet b) { return _mm512_maskz_max_pd(kAll, b, a); }
inline Packet pand(Packet a, Packet b) { return _mm512_and_pd(a, b); }
inline Packet por(Packet a, Packet b) { return _mm512_or_pd(a, b); }
inline Packet pandnot(Packet a, Packet b) { return _mm512_andnot_pd(b, a); }
inline Packet pcmp_lt(Packet a, Packet b) { return from_mask(_mm512_cmp_pd_mask(a, b, _CMP_LT_OQ)); }
inline Packet pcmp_le(Packet a, Packet b) { return from_mask(_mm512_cmp_pd_mask(a, b, _CMP_LE_OQ)); }
inline Packet pselect(Packet m, Packet a, Packet b) {  // bitwise m ? a : b in one instruction
  return _mm512_castsi512_pd(_mm512_ternarylogic_epi64(_mm512_castpd_si512(m), _mm512_castpd_si512(a), _mm512_castpd_si512(b), 0xCA));
}
inline double predux(Packet a) {
  const __m256d s4 = _mm256_add_pd(_mm512_maskz_extractf64x4_pd(kAll4, a, 0), _mm512_maskz_extractf64x4_pd(kAll4, a, 1));
  const __m128d s = _mm_add_pd(_mm256_castpd256_pd128(s4), _mm256_extractf128_pd(s4, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}
inline double predux_min(Packet a) {
  const __m256d s4 = _mm256_min_pd(_mm512_maskz_extractf64x4_pd(kAll4, a, 1), _mm512_maskz_extractf64x4_pd(kAll4, a, 0));
  const __m128d s = _mm_min_pd(_mm256_extractf128_pd(s4, 1), _mm256_castpd256_pd128(s4));
  return _mm_cvtsd_f64(_mm_min_sd(_mm_unpackhi_pd(s, s), s));
}
inline bool any_lane(Packet m) { return _mm512_test_epi64_mask(_mm512_castpd_si512(m), _mm512_castpd_si512(m)) != 0; }
inline void ptranspose(PacketBlock<Packet, 8>& b) {
  Packet t[8], u[8];
  for (int k = 0; k < 4; ++k) {
    t[2 * k] = _mm512_maskz_unpacklo_pd(kAll, b.packet[2 * k], b.packet[2 * k + 1]);      // rows 2k, 2k+1: columns 0, 2, 4, 6
    t[2 * k + 1] = _mm512_maskz_unpackhi_pd(kAll, b.packet[2 * k], b.packet[2 * k + 1]);  // columns 1, 3, 5, 7
  }
  for (int h = 0; h < 2; ++h) {  // rows 4h … 4h + 3
    u[4 * h + 0] = _mm512_maskz_shuffle_f64x2(kAll, t[4 * h], t[4 * h + 2], 0x88);      // columns 0, 4
    u[4 * h + 1] = _mm512_maskz_shuffle_f64x2(kAll, t[4 * h], t[4 * h + 2], 0xDD);      // columns 2, 6
    u[4 * h + 2] = _mm512_maskz_shuffle_f64x2(kAll, t[4 * h + 1], t[4 * h + 3], 0x88);  // columns 1, 5
    u[4 * h + 3] = _mm512_maskz_shuffle_f64x2(kAll, t[4 * h + 1], t[4 * h + 3], 0xDD);  // columns 3, 7
  }
  b.packet[0] = _mm512_maskz_shuffle_f64x2(kAll, u[0], u[4], 0x88);
  b.packet[4] = _mm512_maskz_shuffle_f64x2(kAll, u[0], u[4], 0xDD);
  b.packet[2] = _mm512_maskz_shuffle_f64x2(kAll, u[1], u[5], 0x88);
  b.packet[6] = _mm512_maskz_shuffle_f64x2(kAll, u[1], u[5], 0xDD);
  b.packet[1] = _mm512_maskz_shuffle_f64x2(kAll, u[2], u[6], 0x88);
  b.packet[5] = _mm512_maskz_shuffle_f64x2(kAll, u[2], u[6], 0xDD);
  b.packet[3] = _mm512_maskz_shuffle_f64x2(kAll, u[3], u[7], 0x88);
  b.packet[7] = _mm512_maskz_shuffle_f64x2(kAll, u[3], u[7], 0xDD);
}
/// 2ⁿ from t = n + 1.5·2⁵², as lanes_sse2's.
inline Packet two_to_rounded(Packet t, Packet magic) {
  const __m512i n = _mm512_sub_epi64(_mm512_castpd_si512(t), _mm512_castpd_si512(magic));
  return _mm512_castsi512_pd(_mm512_maskz_slli_epi64(kAll, _mm512_add_epi64(n, _mm512_set1_epi64(1023)), 52));
}
}  // namespace lanes_avx512
FABRICS_TARGET_END
#undef FABRICS_LANES_SCALAR_OPS
#undef FABRICS_LANES_COMMON

// Each set's kernels see `ep` (their operations), DoublePacket and kDoubleLanes.
namespace simd_sse2 {
namespace ep = lanes_sse2;
using DoublePacket = ep::Packet;    ///< the set's packet
constexpr int kDoubleLanes = 2;     ///< doubles per packet
using ep::any_lane, ep::two_to_rounded;
}  // namespace simd_sse2
namespace simd_avx2 {
namespace ep = lanes_avx2;
using DoublePacket = ep::Packet;    ///< the set's packet
constexpr int kDoubleLanes = 4;     ///< doubles per packet
using ep::any_lane, ep::two_to_rounded;
}  // namespace simd_avx2
namespace simd_avx512 {
namespace ep = lanes_avx512;
using DoublePacket = ep::Packet;    ///< the set's packet
constexpr int kDoubleLanes = 8;     ///< doubles per packet
using ep::any_lane, ep::two_to_rounded;
}  // namespace simd_avx512

#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#else
namespace simd_generic {
namespace ep = Eigen::internal;
using DoublePacket = ep::packet_traits<double>::type;            ///< Eigen's widest packet of the build
constexpr int kDoubleLanes = ep::packet_traits<double>::size;    ///< doubles per packet
/// Whether any lane of the comparison mask \p m is set.
template <class L>
inline bool any_lane(const L& m) { return ep::predux_any(m); }
}  // namespace simd_generic
#endif  // FABRICS_SIMD_BASE > 0

/// The build's own kernel set (its flags' instruction set), e.g. for tests of one set's helpers.
#if FABRICS_SIMD_BASE == 3
namespace simd_build = simd_avx512;
#elif FABRICS_SIMD_BASE == 2
namespace simd_build = simd_avx2;
#elif FABRICS_SIMD_BASE == 1
namespace simd_build = simd_sse2;
#else
namespace simd_build = simd_generic;
#endif

}  // namespace internal
}  // namespace fabrics

/// The kernel call `fn(args…)` in the widest compiled set the CPU runs (see the file comment); \p fn
/// is a kernel's name in the sets' namespaces, e.g. `barrier_term_scalars` or `guard_screen<N>`.
#if FABRICS_SIMD_BASE == 0
#define FABRICS_SIMD_CALL(fn, ...) ::fabrics::internal::simd_generic::fn(__VA_ARGS__)
#elif !FABRICS_SIMD_DISPATCH && FABRICS_SIMD_BASE == 3
#define FABRICS_SIMD_CALL(fn, ...) ::fabrics::internal::simd_avx512::fn(__VA_ARGS__)
#elif !FABRICS_SIMD_DISPATCH && FABRICS_SIMD_BASE == 2
#define FABRICS_SIMD_CALL(fn, ...) ::fabrics::internal::simd_avx2::fn(__VA_ARGS__)
#elif !FABRICS_SIMD_DISPATCH
#define FABRICS_SIMD_CALL(fn, ...) ::fabrics::internal::simd_sse2::fn(__VA_ARGS__)
#elif FABRICS_SIMD_BASE == 2
#define FABRICS_SIMD_CALL(fn, ...)                                                                                  \
  (::fabrics::simd_level() == ::fabrics::SimdLevel::kAvx512 ? ::fabrics::internal::simd_avx512::fn(__VA_ARGS__) \
                                                            : ::fabrics::internal::simd_avx2::fn(__VA_ARGS__))
#else
#define FABRICS_SIMD_CALL(fn, ...)                                                                                    \
  (::fabrics::simd_level() == ::fabrics::SimdLevel::kAvx512 ? ::fabrics::internal::simd_avx512::fn(__VA_ARGS__)   \
   : ::fabrics::simd_level() == ::fabrics::SimdLevel::kAvx2 ? ::fabrics::internal::simd_avx2::fn(__VA_ARGS__)     \
                                                            : ::fabrics::internal::simd_sse2::fn(__VA_ARGS__))
#endif
