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

}  // namespace fabrics

// The guard kernels (internal::simd_<set>::guard_screen, row_capacities), once per set.
#define FABRICS_SIMD_KERNELS <fabrics/control/kernels/guard_kernels.inc>
#include <fabrics/core/simd_foreach.hpp>

namespace fabrics {
namespace internal {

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
  FABRICS_SIMD_CALL(row_capacities, batch, bound, capacity.data(), n2.data());
  auto flag = s.s2.head(n);  // the cheap rejection on packets first; the exact test decides the flagged pairs
  if (FABRICS_SIMD_CALL(guard_screen, batch, capacity.data(), n2.data(), dt, p, flag.data()) == 0) return;  // every pair can stop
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
