// The clearance guard's kernels of control/guard.hpp (packet screen, row capacities), over one
// instruction set's lanes: compiled once per set by core/simd_foreach.hpp (see core/simd.hpp),
// after the batch kernels (core/kernels/batch_kernels.inc). No include guard, no includes.
// NOLINT(build/header_guard)

/// The guard's cheap rejection over a whole batch, on packets: \p flag[k] = 1 where pair k may not
/// be able to stop in time (guard_gather_one's test, with a relative slack of 1e-9 so that rounding
/// never drops a pair the exact test keeps), else 0. Whole packets (for_packets: \p capacity, \p n2
/// and \p flag have the room of a PairBatch's scratch arrays); returns the number of pairs flagged.
template <int N>
inline int guard_screen(const PairBatch<N>& batch, const double* capacity, const double* n2, double dt, const GuardParams& p, double* flag) {
  const double *x = batch.x().data(), *xd = batch.xd().data(), *off = batch.relief_offsets().data(),
               *slope = batch.relief_slopes().data(), *keep = batch.relief_keeps().data();
  using L = DoublePacket;
  L flagged = ep::pset1<L>(0.0);
  for_packets(batch.size(), [&](int i, const L& valid) {
    auto k = [](double v) { return ep::pset1<L>(v); };
    const L zero = k(0.0), one = k(1.0);
    const L sl = load<L>(slope + i), cap = load<L>(capacity + i);
    // two divisions a packet (the divider is the narrowest unit): 1/slope and 1/brake
    const L inv_sl = ep::pdiv(one, sl);
    const L gap = ep::psub(ep::pmul(ep::psub(load<L>(x + i), load<L>(off + i)), inv_sl), ep::pmin(k(p.margin), load<L>(keep + i)));
    const L brake_sl = ep::pmul(k(p.brake_fraction), cap);  // brake · slope
    const L brake = ep::pmul(brake_sl, inv_sl);
    const L inv_brake = ep::pdiv(sl, brake_sl);
    const L v_in = ep::pmax(zero, ep::pnegate(ep::pmul(load<L>(xd + i), inv_sl)));
    const L reach = ep::padd(ep::padd(ep::pmul(v_in, k(dt)), ep::pmul(ep::pmul(k(0.5), ep::pmul(v_in, v_in)), inv_brake)),
                             ep::pmul(k(0.5 * dt * dt), brake));
    const L movable = ep::pand(ep::pcmp_lt(k(1e-9), cap), ep::pcmp_lt(k(1e-12), load<L>(n2 + i)));
    // rejected only where the gap surely exceeds the reach (a NaN goes on to the exact test)
    const L far = ep::pcmp_lt(ep::padd(reach, ep::pmul(k(1e-9), ep::padd(one, ep::pabs(reach)))), gap);
    const L f = ep::pand(ep::pandnot(movable, far), one);
    store(flag + i, f);
    flagged = ep::padd(flagged, ep::pand(valid, f));
  });
  return static_cast<int>(lanes_sum(flagged));
}

/// Each row's capacity Σⱼ|Jⱼ| bound ⱼ and squared norm ‖J‖² over \p batch, in joint order: L rows
/// at a time (L the packet's lanes), their packets transposed in registers so the sums run down
/// the lanes without a horizontal reduction; the remaining rows one by one.
template <int N>
inline void row_capacities(const PairBatch<N>& batch, const Vec<N>& bound, double* capacity, double* n2) {
  constexpr int P = PairBatch<N>::padded, L = kDoubleLanes;
  const double* rows = batch.row_data();
  const int n = batch.size();
  int k = 0;
  if constexpr (L > 1 && P % L == 0) {
    using Pk = DoublePacket;
    for (; k + L <= n; k += L) {
      Pk cap = ep::pzero(Pk{}), sq = ep::pzero(Pk{});
      for (int g = 0; g < P / L; ++g) {
        ep::PacketBlock<Pk, L> tile;
        for (int r = 0; r < L; ++r) tile.packet[r] = ep::ploadu<Pk>(rows + static_cast<std::ptrdiff_t>(k + r) * P + g * L);
        ep::ptranspose(tile);  // tile.packet[j]: lane g·L + j of the L rows
        for (int j = 0; j < L && g * L + j < N; ++j) {
          cap = ep::padd(cap, ep::pmul(ep::pabs(tile.packet[j]), ep::pset1<Pk>(bound[g * L + j])));
          sq = ep::padd(sq, ep::pmul(tile.packet[j], tile.packet[j]));
        }
      }
      ep::pstoreu(capacity + k, cap);
      ep::pstoreu(n2 + k, sq);
    }
  }
  for (; k < n; ++k) {
    const double* r = rows + static_cast<std::ptrdiff_t>(k) * P;
    double cap = 0, sq = 0;
    for (int j = 0; j < N; ++j) {
      cap += std::abs(r[j]) * bound[j];
      sq += r[j] * r[j];
    }
    capacity[k] = cap;
    n2[k] = sq;
  }
}
