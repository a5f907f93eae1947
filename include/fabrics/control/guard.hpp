/// \file
/// The clearance guard as an algorithm (model/data style): the distance pairs near contact
/// (PairBatch rows: x, ẋ, J, J̇q̇) get the constraint that they can still stop a margin clear, and an
/// acceleration is moved onto those half-spaces inside a per-joint box. FabricController runs it
/// after the (Mₑ + αI) rule; it reads the repulsion components' batches (no second gather of
/// states). Units: SI.
#pragma once

#include <fabrics/control/limits.hpp>
#include <fabrics/core/pair_batch.hpp>

#include <vector>

namespace fabrics {

/// Settings of the clearance guard.
struct GuardParams {
  /// Run it (off only to study the raw fabric).
  bool enabled = true;
  /// Distance (m) kept between a sphere and an obstacle or another sphere.
  double margin = 0.01;
  /// A pair's braking deceleration is this fraction of its capacity Σⱼ|Jⱼ| q̈′ⱼ (the joints also
  /// serve the other pairs and the attractors).
  double brake_fraction = 0.3;
  /// Alternating-projection sweeps at most.
  int sweeps = 6;

  /// \throws Error naming the field that is out of range.
  void validate() const {
    if (!(margin >= 0 && std::isfinite(margin))) throw Error("GuardParams::margin must be >= 0");
    if (!(brake_fraction > 0 && brake_fraction <= 1)) throw Error("GuardParams::brake_fraction must be in (0, 1]");
    if (sweeps < 1) throw Error("GuardParams::sweeps must be >= 1");
  }
};

/// Buffers of the clearance guard: this step's constrained pairs (reserve() outside the loop).
template <int N>
struct ClearanceGuardData {
  /// One constraint J q̈ ≥ need on row \p row of \p batch.
  struct Pair {
    const PairBatch<N>* batch;
    int row;
    double need;
    double inv_norm2;  ///< 1 / ‖J‖²
  };
  std::vector<Pair> pairs;  ///< the constraints of this step
  int corrected = 0;        ///< constraints the first sweep corrected

  /// Room for \p n constraints.
  void reserve(int n) { pairs.reserve(static_cast<size_t>(std::max(n, 1))); }
  /// Drops this step's constraints.
  void clear() {
    pairs.clear();
    corrected = 0;
  }
};

namespace internal {
FABRICS_SIMD_BEGIN  // ISA-named, as the barrier kernels (core/pair_batch.hpp)
/// The guard's cheap rejection over a whole batch, on packets: \p flag[k] = 1 where pair k may not
/// be able to stop in time (guard_gather_one's test, with a relative slack of 1e-9 so that rounding
/// never drops a pair the exact test keeps), else 0. Whole packets (for_packets: \p capacity, \p n2
/// and \p flag have the room of a PairBatch's scratch arrays); returns the number of pairs flagged.
template <int N>
int guard_screen(const PairBatch<N>& batch, const double* capacity, const double* n2, double dt, const GuardParams& p, double* flag) {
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
void row_capacities(const PairBatch<N>& batch, const Vec<N>& bound, double* capacity, double* n2) {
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
FABRICS_SIMD_END

/// Pair \p k of \p batch as a guard constraint, if it could not stop p.margin clear (see
/// guard_gather); \p capacity = Σⱼ|Jⱼ| bound ⱼ and \p n2 = ‖J‖² of its row.
template <int N>
void guard_gather_one(ClearanceGuardData<N>& data, const PairBatch<N>& batch, int k, double capacity, double n2, double dt,
                      const GuardParams& p) {
  // in geometric units (the goal approach's relief, PairRelief): d = (x − offset)/slope, ḋ = ẋ/slope
  const PairRelief rel = batch.relief(k);
  const double xd = batch.xd(k) / rel.slope;
  const double gap = (batch.x(k) - rel.offset) / rel.slope - std::min(p.margin, rel.keep);  // room to the margin
  if (!(capacity > 1e-9) || !(n2 > 1e-12)) return;  // a pair no joint can move
  const double brake = p.brake_fraction * capacity / rel.slope;
  const double v_in = std::max(0.0, -xd);  // cheap rejection: can stop from this speed with a step to spare
  if (gap > v_in * dt + 0.5 * v_in * v_in / brake + 0.5 * brake * dt * dt) return;
  // the row is slope·∂d/∂q and ẍ = slope·d̈ + bend: J q̈ ≥ slope·(d̈ needed) + bend − J̇q̇
  data.pairs.push_back({&batch, k, rel.slope * (-brake_limit(gap, -xd, dt, brake)) + rel.bend - batch.jdot_qdot(k), 1.0 / n2});
}
}  // namespace internal

/// Gathers the pairs of \p batch that could not stop p.margin clear (of the geometric distance,
/// min(p.margin, keep) where the goal approach relieves the pair: PairRelief) braking at
/// p.brake_fraction · Σⱼ|Jⱼ| \p bound ⱼ from their present rate (pairs no joint can move are
/// skipped): each becomes J q̈ ≥ −brake_limit(x − margin, −ẋ) − J̇q̇. Approaching pairs are gathered
/// first, then the others (the projections visit them in that order). Every row's capacity and
/// ‖J‖² come from one pass over the batch's rows (internal::row_capacities), and the cheap
/// rejection from one packet pass (internal::guard_screen), in the batch's scratch arrays, which
/// are free between evaluations.
template <int N>
void guard_gather(ClearanceGuardData<N>& data, const PairBatch<N>& batch, double dt, const Vec<N>& bound, const GuardParams& p) {
  const int n = batch.size();
  if (n == 0) return;
  auto s = batch.scratch();
  auto capacity = s.s0.head(n);
  auto n2 = s.s1.head(n);
  internal::row_capacities(batch, bound, capacity.data(), n2.data());
  auto flag = s.s2.head(n);  // the cheap rejection on packets first; the exact test decides the flagged pairs
  if (internal::guard_screen(batch, capacity.data(), n2.data(), dt, p, flag.data()) == 0) return;  // every pair can stop
  for (int pass = 0; pass < 2; ++pass)
    for (int k = 0; k < n; ++k)
      if (flag[k] != 0 && (batch.xd(k) < 0) == (pass == 0)) internal::guard_gather_one(data, batch, k, capacity[k], n2[k], dt, p);
}

/// Moves \p qdd onto the gathered half-spaces by alternating projections (Euclidean, joint space),
/// clamping into [\p lo, \p hi] after each sweep that changed it, for at most p.sweeps sweeps.
/// Alternating projections onto half-spaces with a common point inside the box converge to a point
/// of the intersection, so with enough sweeps satisfiable constraints are met (the test measures how
/// many sweeps); constraints that cannot all be met (an obstacle driven into the arm) are met as far
/// as the box allows — the arm retreats as hard as it may. A result that the sweeps changed is inside
/// the box; the controller clamps into it afterwards in any case. Returns the number of constraints
/// the first sweep corrected.
template <int N>
int guard_project(ClearanceGuardData<N>& data, const Vec<N>& lo, const Vec<N>& hi, const GuardParams& p, Vec<N>& qdd) {
  data.corrected = 0;
  for (int it = 0; it < p.sweeps && !data.pairs.empty(); ++it) {
    bool changed = false;
    for (const auto& g : data.pairs) {
      const auto J = g.batch->row(g.row);
      const double have = J.dot(qdd.transpose());
      if (have >= g.need) continue;
      qdd += J.transpose() * ((g.need - have) * g.inv_norm2);
      changed = true;
      if (it == 0) ++data.corrected;
    }
    if (!changed) break;
    qdd = qdd.cwiseMax(lo).cwiseMin(hi);
  }
  return data.corrected;
}

}  // namespace fabrics
