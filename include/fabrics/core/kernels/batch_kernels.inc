// The barrier kernels of core/pair_batch.hpp, over one instruction set's lanes: compiled once per
// set by core/simd_foreach.hpp into fabrics::internal::simd_<set> (see core/simd.hpp), where `ep`,
// DoublePacket, kDoubleLanes, any_lane and two_to_rounded are the set's. Written once over a lane
// type L (the set's packet for the body of a batch, double for its tail); masks come from
// comparisons and select values, so the code has no branches. No include guard, no includes.
// NOLINT(build/header_guard)


/// e^x for x ≤ 0 (x below −708 is taken as −708: e^x ≈ 3e-308 instead of an underflow to 0; Eigen's
/// pexp, below, keeps e^x down to −709.78 and clamps there), on
/// packets without a division (the divider is the kernels' narrowest unit; Eigen's pexp has one,
/// and on SSE2 emulates the rounding instructions SSE2 lacks; BM_BarrierKernel compares): x = n ln2
/// + r with n rounded by the 1.5·2⁵² trick, |r| ≤ ln2/2, e^r by its Taylor series to degree 12
/// (truncation below 2.5e-16 relative) and 2ⁿ written into the exponent bits (two_to_rounded).
/// Single doubles use std::exp; simd_generic Eigen's pexp.
inline double exp_nonpositive(double x) { return std::exp(x); }
#if FABRICS_LANES > 0
inline DoublePacket exp_nonpositive(const DoublePacket& xin) {
  using L = DoublePacket;
  auto c = [](double v) { return ep::pset1<L>(v); };
  const L x = ep::pmax(xin, c(-708.0));
  const L magic = c(6755399441055744.0);  // 1.5 · 2⁵²
  const L t = ep::pmadd(x, c(1.4426950408889634), magic);
  const L n = ep::psub(t, magic);  // round(x / ln2)
  // Cody–Waite: ln2's high part (n·ln2_hi exact) and low part
  const L r = ep::psub(ep::psub(x, ep::pmul(n, c(0.693147180369123816490))), ep::pmul(n, c(1.90821492927058770002e-10)));
  // e^r = Σₖ rᵏ/k!, k ≤ 12, by Estrin's scheme (a short dependency chain, so consecutive packets overlap)
  const L r2 = ep::pmul(r, r), r4 = ep::pmul(r2, r2), r8 = ep::pmul(r4, r4);
  const L a0 = ep::pmadd(r, c(1.0), c(1.0)), a1 = ep::pmadd(r, c(1.0 / 6), c(1.0 / 2)), a2 = ep::pmadd(r, c(1.0 / 120), c(1.0 / 24)),
          a3 = ep::pmadd(r, c(1.0 / 5040), c(1.0 / 720)), a4 = ep::pmadd(r, c(1.0 / 362880), c(1.0 / 40320)),
          a5 = ep::pmadd(r, c(1.0 / 39916800), c(1.0 / 3628800));
  const L b0 = ep::pmadd(a1, r2, a0), b1 = ep::pmadd(a3, r2, a2), b2 = ep::pmadd(a5, r2, a4);
  const L d0 = ep::pmadd(b1, r4, b0), d1 = ep::pmadd(c(1.0 / 479001600), r4, b2);
  return ep::pmul(ep::pmadd(d1, r8, d0), two_to_rounded(t, magic));
}
#else
inline DoublePacket exp_nonpositive(const DoublePacket& x) { return ep::pexp(x); }
#endif

/// exp(−|z|) and ψ′ of a barrier on lanes of distances \p x (no cutoff applied): the ramp's
/// z = −α(max(x, x_min) − x₀), e = exp(−|z|), ψ′ = −k_b/xₑ² − k_r σ(z) with σ(z) = 1/(1 + e) for
/// z ≥ 0 and e/(1 + e) below (as BarrierPotential::derivative), and 1/xₑ. One division gives both
/// reciprocals: q = 1/(xₑ(1 + e)), 1/xₑ = (1 + e)q and 1/(1 + e) = xₑq (a few ulp; the divider is
/// the kernels' narrowest unit).
template <class L>
struct BarrierLanes {
  L xe, z, e, d, inv;
  BarrierLanes(const BarrierParams& p, const L& x) {
    const L one = ep::pset1<L>(1.0);
    xe = ep::pmax(x, ep::pset1<L>(p.floor));
    z = ep::pmul(ep::pset1<L>(-p.sharpness), ep::psub(xe, ep::pset1<L>(p.offset)));
    e = exp_nonpositive(ep::pnegate(ep::pabs(z)));
    const L one_e = ep::padd(one, e);
    const L q = ep::pdiv(one, ep::pmul(xe, one_e));
    inv = ep::pmul(one_e, q);
    const L sigma = ep::pmul(ep::pselect(ep::pcmp_le(ep::pzero(x), z), one, e), ep::pmul(xe, q));
    d = ep::psub(ep::pnegate(ep::pmul(ep::pset1<L>(p.barrier_gain), ep::pmul(inv, inv))), ep::pmul(ep::pset1<L>(p.relu_gain), sigma));
  }
};
/// log1p(e) for e in [0, 1] by arithmetic alone: 2 atanh(s) = 2(s + s³/3 + … + s¹⁹/19) with
/// s = e/(2 + e), or ln 2 + 2 atanh((e − 1)/(e + 3)) above √2 − 1, so |s| ≤ 0.172 and the series
/// is truncated below 1e-17 relative. No 1 + e is formed, so small e keeps its relative accuracy.
template <class L>
inline L log1p_unit(const L& e) {
  const L hi = ep::pcmp_lt(ep::pset1<L>(0.41421356237309503), e);
  const L s = ep::pdiv(ep::pselect(hi, ep::psub(e, ep::pset1<L>(1.0)), e), ep::padd(e, ep::pselect(hi, ep::pset1<L>(3.0), ep::pset1<L>(2.0))));
  // Σₖ s²ᵏ/(2k + 1), k ≤ 9, by Estrin's scheme in t = s²
  auto c = [](double v) { return ep::pset1<L>(v); };
  auto fma = [](const L& a, const L& b, const L& d) { return ep::padd(ep::pmul(a, b), d); };  // a·b + d
  const L t = ep::pmul(s, s), t2 = ep::pmul(t, t), t4 = ep::pmul(t2, t2), t8 = ep::pmul(t4, t4);
  const L a0 = fma(t, c(1.0 / 3), c(1.0)), a1 = fma(t, c(1.0 / 7), c(1.0 / 5)), a2 = fma(t, c(1.0 / 11), c(1.0 / 9)),
          a3 = fma(t, c(1.0 / 15), c(1.0 / 13)), a4 = fma(t, c(1.0 / 19), c(1.0 / 17));
  const L b0 = fma(a1, t2, a0), b1 = fma(a3, t2, a2);
  const L p = fma(a4, t8, fma(b1, t4, b0));
  return ep::padd(ep::pmul(ep::pmul(ep::pset1<L>(2.0), s), p), ep::pand(hi, ep::pset1<L>(0.69314718055994531)));
}
/// Runs \p body(i, valid) over [0, n) in whole packets of kDoubleLanes: the last one reads and
/// writes lanes up to n rounded up to kDoubleLanes (the caller's arrays have that room, e.g. a
/// PairBatch's), and \p valid masks the lanes below n.
template <class Body>
inline void for_packets(int n, Body&& body) {
  using L = DoublePacket;
  const L count = ep::pset1<L>(static_cast<double>(n));
  for (int i = 0; i < n; i += kDoubleLanes) body(i, ep::pcmp_lt(ep::plset<L>(static_cast<double>(i)), count));
}
/// Loads lanes of type L from \p p.
template <class L>
inline L load(const double* p) {
  return ep::ploadu<L>(p);
}
/// Stores lanes \p v to \p p.
template <class L>
inline void store(double* p, const L& v) {
  ep::pstoreu(p, v);
}
/// Sum of the lanes.
inline double lanes_sum(const DoublePacket& v) { return ep::predux(v); }
/// A double's own value (the tail's "sum").
inline double lanes_sum(double v) { return v; }
/// Least lane.
inline double lanes_min(const DoublePacket& v) { return ep::predux_min(v); }
/// A double's own value (the tail's "minimum").
inline double lanes_min(double v) { return v; }

/// The rule of BarrierPairs::add_all over \p n candidates: candidate i is kept when x[i] < \p act
/// and (ẋ[i] < 0 or x[i] < \p range). With \p partition the kept approaching candidates' indices
/// go to \p first and the other kept ones' to \p second (each room for n), else every kept index
/// to \p first; in candidate order. Sets \p n1 and \p n2 to the counts and returns how many kept
/// candidates approach. On AVX-512 (VL) builds 8 candidates at a time: the rule as mask
/// comparisons and the indices compressed in a register (a whole 8-lane store, which the room for
/// n always holds); elsewhere, and for the last candidates, one at a time without a branch.
inline int select_pairs(int n, const double* x, const double* xd, double act, double range, bool partition, int* first, int* second,
                        int& n1, int& n2) {
  int k1 = 0, k2 = 0, approaching = 0, i = 0;
#if FABRICS_LANES == 8
  const __m512d vact = _mm512_set1_pd(act), vrange = _mm512_set1_pd(range), zero = _mm512_setzero_pd();
  __m256i idx = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i step = _mm256_set1_epi32(8);
  for (; i + 8 <= n; i += 8) {
    const __m512d xv = _mm512_loadu_pd(x + i), vv = _mm512_loadu_pd(xd + i);
    const __mmask8 closing = _mm512_cmp_pd_mask(vv, zero, _CMP_LT_OQ);
    const __mmask8 keep = _mm512_cmp_pd_mask(xv, vact, _CMP_LT_OQ) & (closing | _mm512_cmp_pd_mask(xv, vrange, _CMP_LT_OQ));
    const __mmask8 a = partition ? static_cast<__mmask8>(keep & closing) : keep;
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(first + k1), _mm256_maskz_compress_epi32(a, idx));
    k1 += __builtin_popcount(a);
    approaching += __builtin_popcount(static_cast<unsigned>(keep & closing));
    if (partition) {
      const __mmask8 b = static_cast<__mmask8>(keep & ~closing);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(second + k2), _mm256_maskz_compress_epi32(b, idx));
      k2 += __builtin_popcount(b);
    }
    idx = _mm256_add_epi32(idx, step);
  }
#endif
  for (; i < n; ++i) {
    const bool closing = xd[i] < 0, keep = (x[i] < act) & (closing | (x[i] < range));  // no branch: bitwise
    first[k1] = i;
    k1 += keep & (closing | !partition);
    second[k2] = i;
    k2 += keep & !closing & partition;
    approaching += keep & closing;
  }
  n1 = k1;
  n2 = k2;
  return approaching;
}

/// The barrier term's per-pair scalars over a batch: metric w, energy force fₑ + wJ̇q̇, geometry
/// w(h₂ + J̇q̇), from distances x, rates ẋ and curvature terms c; returns Σ w ẋ² (= 2Lₑ). Whole
/// packets (for_packets): every array has room up to n rounded up to kDoubleLanes, as a PairBatch's.
inline double barrier_term_scalars(const BarrierParams& P, const BarrierEnergy& E, int n, const double* x, const double* xd,
                                   const double* c, double* w, double* fe, double* g) {
  using L = DoublePacket;
  L twice_L = ep::pset1<L>(0.0);
  const bool same_floor = E.floor() == P.floor;  // the energy's 1/xₑ is the geometry's (the built-in repulsions)
  for_packets(n, [&](int i, const L& valid) {
    const L zero = ep::pset1<L>(0.0);
    const L xi = load<L>(x + i), vi = load<L>(xd + i), ci = load<L>(c + i);
    const L v2 = ep::pmul(vi, vi);
    const BarrierLanes<L> b(P, xi);
    // energy: w = k(1/xₑ − 1/x_c) while approaching inside the cutoff, fₑ = −k ẋ²/(2xₑ²) above the floor
    const L inv = same_floor ? b.inv : ep::pdiv(ep::pset1<L>(1.0), ep::pmax(xi, ep::pset1<L>(E.floor())));
    const L ic = ep::pset1<L>(E.inv_cutoff());
    const L on = ep::pand(ep::pcmp_lt(vi, zero), ep::pcmp_lt(ic, inv));
    const L wi = ep::pand(on, ep::pmul(ep::pset1<L>(E.gain()), ep::psub(inv, ic)));
    const L fi = ep::pmul(ep::pmul(ep::pmul(ep::pset1<L>(-0.5 * E.gain()), v2), inv), inv);
    const L f_on = ep::pand(ep::pand(on, ep::pcmp_lt(ep::pset1<L>(E.floor()), xi)), fi);
    // geometry h₂ = ẋ² ψ′(x) (ψ′ = 0 beyond the geometry's cutoff)
    const L h = ep::pand(ep::pcmp_lt(xi, ep::pset1<L>(P.cutoff)), ep::pmul(v2, b.d));
    store(w + i, wi);
    store(fe + i, ep::padd(f_on, ep::pmul(wi, ci)));
    store(g + i, ep::pmul(wi, ep::padd(h, ci)));
    twice_L = ep::padd(twice_L, ep::pand(valid, ep::pmul(wi, v2)));
  });
  return lanes_sum(twice_L);
}

/// The forcing barrier over a batch: ψ′ (0 beyond the cutoff) into \p d; returns Σ ψ (each ψ shifted
/// by \p psi_cutoff so it is 0 at the cutoff, tangent-line continued below the floor). Whole packets,
/// as barrier_term_scalars; a packet with every distance at or beyond the cutoff stores ψ′ = 0 and
/// skips the exponential and the logarithm (it adds nothing: most pairs of an obstacle batch are
/// approaching pairs beyond the forcing range).
inline double barrier_potential_scalars(const BarrierParams& P, double psi_cutoff, int n, const double* x, double* d) {
  using L = DoublePacket;
  L psi = ep::pset1<L>(0.0);
  for_packets(n, [&](int i, const L& valid) {
    const L zero = ep::pset1<L>(0.0);
    const L xi = load<L>(x + i);
    const L in = ep::pcmp_lt(xi, ep::pset1<L>(P.cutoff));
    if (!any_lane(in)) {  // every lane beyond the cutoff: ψ′ = 0 and ψ − ψ(cutoff) = 0 (most of an obstacle batch)
      store(d + i, zero);
      return;
    }
    const BarrierLanes<L> b(P, xi);
    const L fl = ep::pset1<L>(P.floor);
    const L ramp = ep::pmul(ep::pset1<L>(P.relu_gain / P.sharpness), ep::padd(ep::pmax(b.z, zero), log1p_unit(b.e)));
    const L below = ep::pand(ep::pcmp_lt(xi, fl), ep::pmul(b.d, ep::psub(xi, fl)));  // tangent line below the floor
    const L p = ep::padd(ep::padd(ep::pmul(ep::pset1<L>(P.barrier_gain), b.inv), ramp), below);
    store(d + i, ep::pand(in, b.d));
    psi = ep::padd(psi, ep::pand(ep::pand(valid, in), ep::psub(p, ep::pset1<L>(psi_cutoff))));
  });
  return lanes_sum(psi);
}

/// The packet the row kernels use for rows of \p P doubles: the set's packet where it tiles a row,
/// else single doubles.
template <int P>
using RowPacket = std::conditional_t<P % kDoubleLanes == 0, DoublePacket, double>;
/// Doubles in RowPacket<P>.
template <int P>
constexpr int kRowLanes = P % kDoubleLanes == 0 ? kDoubleLanes : 1;

/// The barrier pullback over \p n stored rows (row k's \p P doubles at rows + k·P, lanes N… 0):
/// M += Σₖ wₖ rₖ rₖᵀ (N × N, column-major at \p M; the lower triangle summed, mirrored, so M stays
/// exactly symmetric), va += Σₖ aₖ rₖ and vb += Σₖ bₖ rₖ (N each). Each row is P/lanes packets;
/// the metric's column j gathers rₖ[j]·(wₖ rₖ), two accumulator sets where a row is one packet
/// (consecutive rows do not wait on one another).
template <int N, int P = kPaddedLanes<N>>
inline void pull_rows(int n, const double* rows, const double* w, const double* a, const double* b, double* M, double* va, double* vb) {
  using Pk = RowPacket<P>;
  constexpr int W = kRowLanes<P>, G = P / W, S = G == 1 ? 2 : 1;
  Pk acc[S][N][G], sa[S][G], sb[S][G];
  const Pk zero = ep::pset1<Pk>(0.0);
  for (int s = 0; s < S; ++s)
    for (int g = 0; g < G; ++g) {
      sa[s][g] = sb[s][g] = zero;
      for (int j = 0; j < N; ++j) acc[s][j][g] = zero;
    }
  auto one = [&](int k, int s) {
    const double* r = rows + static_cast<std::ptrdiff_t>(k) * P;
    const Pk wk = ep::pset1<Pk>(w[k]), ak = ep::pset1<Pk>(a[k]), bk = ep::pset1<Pk>(b[k]);
    for (int g = 0; g < G; ++g) {
      const Pk rg = ep::ploadu<Pk>(r + g * W), t = ep::pmul(wk, rg);
      for (int j = 0; j < N; ++j) acc[s][j][g] = ep::pmadd(ep::pset1<Pk>(r[j]), t, acc[s][j][g]);
      sa[s][g] = ep::pmadd(ak, rg, sa[s][g]);
      sb[s][g] = ep::pmadd(bk, rg, sb[s][g]);
    }
  };
  int k = 0;
  if constexpr (S == 2)
    for (; k + 1 < n; k += 2) {
      one(k, 0);
      one(k + 1, 1);
    }
  for (; k < n; ++k) one(k, 0);
  double col[P], ta[P], tb[P];
  for (int g = 0; g < G; ++g) {
    Pk pa = sa[0][g], pb = sb[0][g];
    if constexpr (S == 2) {
      pa = ep::padd(pa, sa[1][g]);
      pb = ep::padd(pb, sb[1][g]);
    }
    ep::pstoreu(ta + g * W, pa);
    ep::pstoreu(tb + g * W, pb);
  }
  for (int i = 0; i < N; ++i) {
    va[i] += ta[i];
    vb[i] += tb[i];
  }
  for (int j = 0; j < N; ++j) {
    for (int g = 0; g < G; ++g) {
      Pk c = acc[0][j][g];
      if constexpr (S == 2) c = ep::padd(c, acc[1][j][g]);
      ep::pstoreu(col + g * W, c);
    }
    M[j * N + j] += col[j];
    for (int i = j + 1; i < N; ++i) {
      M[j * N + i] += col[i];
      M[i * N + j] += col[i];
    }
  }
}

/// v += Σₖ dₖ rₖ over \p n stored rows (as pull_rows): the potential's pullback Aᵀ d.
template <int N, int P = kPaddedLanes<N>>
inline void pull_rows(int n, const double* rows, const double* d, double* v) {
  using Pk = RowPacket<P>;
  constexpr int W = kRowLanes<P>, G = P / W;
  Pk s0[G], s1[G];
  for (int g = 0; g < G; ++g) s0[g] = s1[g] = ep::pset1<Pk>(0.0);
  int k = 0;
  for (; k + 1 < n; k += 2) {
    const double *r0 = rows + static_cast<std::ptrdiff_t>(k) * P, *r1 = r0 + P;
    const Pk d0 = ep::pset1<Pk>(d[k]), d1 = ep::pset1<Pk>(d[k + 1]);
    for (int g = 0; g < G; ++g) {
      s0[g] = ep::pmadd(d0, ep::ploadu<Pk>(r0 + g * W), s0[g]);
      s1[g] = ep::pmadd(d1, ep::ploadu<Pk>(r1 + g * W), s1[g]);
    }
  }
  if (k < n) {
    const double* r0 = rows + static_cast<std::ptrdiff_t>(k) * P;
    for (int g = 0; g < G; ++g) s0[g] = ep::pmadd(ep::pset1<Pk>(d[k]), ep::ploadu<Pk>(r0 + g * W), s0[g]);
  }
  double t[P];
  for (int g = 0; g < G; ++g) ep::pstoreu(t + g * W, ep::padd(s0[g], s1[g]));
  for (int i = 0; i < N; ++i) v[i] += t[i];
}

/// Jacobian rows (N joints, P = kPaddedLanes<N> doubles) along normals, straight from a by-sphere Jacobian \p J (sphere s's rows along x,
/// y, z at J + 3P·s, P doubles each): row k of \p out (P doubles at out + k·P) = (nx[i] J_s,x +
/// ny[i] J_s,y + nz[i] J_s,z) ⊙ \p mask for k < \p count, with i = \p offset + idx[k] and s =
/// sphere[idx[k]] (or i where \p sphere is null); \p mask (P doubles) may be null (none). Where
/// \p scale is not null, row k is then multiplied by scale[i] (the goal approach's slopes).
template <int N, int P = kPaddedLanes<N>>
inline void project_rows(int count, const int* idx, int offset, const int* sphere, const double* J, const double* nx, const double* ny,
                         const double* nz, const double* mask, double* out, const double* scale = nullptr) {
  using Pk = RowPacket<P>;
  constexpr int W = kRowLanes<P>, G = P / W;
  Pk m[G];
  for (int g = 0; g < G; ++g) m[g] = mask ? ep::ploadu<Pk>(mask + g * W) : ep::pset1<Pk>(1.0);
  for (int k = 0; k < count; ++k) {
    const int i = offset + idx[k], s = sphere ? sphere[idx[k]] : i;
    const double* js = J + static_cast<std::ptrdiff_t>(3 * P) * s;
    const Pk x = ep::pset1<Pk>(nx[i]), y = ep::pset1<Pk>(ny[i]), z = ep::pset1<Pk>(nz[i]);
    for (int g = 0; g < G; ++g) {
      const Pk r = ep::padd(ep::padd(ep::pmul(x, ep::ploadu<Pk>(js + g * W)), ep::pmul(y, ep::ploadu<Pk>(js + P + g * W))),
                            ep::pmul(z, ep::ploadu<Pk>(js + 2 * P + g * W)));
      const Pk rm = mask ? ep::pmul(r, m[g]) : r;
      ep::pstoreu(out + static_cast<std::ptrdiff_t>(k) * P + g * W, scale ? ep::pmul(rm, ep::pset1<Pk>(scale[i])) : rm);
    }
  }
}

/// Axis \p c of the \p S spheres' Jacobians (\p in: S × N, column-major) into the by-sphere layout
/// (\p out: sphere s's row along axis c at (3s + c)·P, P padded lanes, those from N on 0): L
/// spheres at a time (L the packet's lanes), L × L tiles transposed in registers; the spheres left
/// one by one.
template <int N, int P = kPaddedLanes<N>>
inline void by_sphere(const double* in, int S, int c, double* out) {
  constexpr int L = kDoubleLanes;
  int s = 0;
  if constexpr (L > 1 && P % L == 0) {
    using Pk = DoublePacket;
    for (; s + L <= S; s += L)
      for (int g = 0; g < P / L; ++g) {
        ep::PacketBlock<Pk, L> tile;
        for (int r = 0; r < L; ++r) tile.packet[r] = g * L + r < N ? ep::ploadu<Pk>(in + (g * L + r) * S + s) : ep::pset1<Pk>(0.0);
        ep::ptranspose(tile);  // tile.packet[r]: joints g·L … g·L + L − 1 of sphere s + r
        for (int r = 0; r < L; ++r) ep::pstoreu(out + (3 * (s + r) + c) * P + g * L, tile.packet[r]);
      }
  }
  for (; s < S; ++s)
    for (int j = 0; j < N; ++j) out[(3 * s + c) * P + j] = in[j * S + s];
}
