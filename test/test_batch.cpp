// The batched barrier kernels (core/pair_batch.hpp) against the per-element path and against std::,
// and the repulsions' batches (the box pass, the self pass, the batch rule) against the per-pair
// formulas. Compiled twice: into fabrics_controller_tests with the build's flags and into fabrics_native_tests
// with -march=native, so the kernels of the widest instruction set of the machine are checked too
// (their lanes are 2 on a portable x86-64 build, 8 with AVX-512).
#include "common.hpp"

#include <fabrics/components/repulsion.hpp>
#include <fabrics/control/guard.hpp>
#include <fabrics/robots/robots.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

using namespace fabrics;
using namespace fabrics::test;

namespace {


/// The same batch seen as a plain batch map, so pull() takes the per-element path.
template <int N>
struct PerElement : BatchMapTag {
  static constexpr int dim = 1;
  const PairBatch<N>* b;
  [[nodiscard]] int size() const { return b->size(); }
  template <class Ctx>
  void evaluate(const Ctx& ctx, int k, TaskState<1, N>& out) const {
    b->evaluate(ctx, k, out);
  }
};

/// A random batch: distances across the barrier's whole range (penetration, the floor, beyond the
/// cutoff), rates of both signs, random rows. With \p far_run, its middle third lies at or beyond
/// 0.25 m (every built-in forcing cutoff), so whole packets are beyond the forcing's cutoff there (the
/// kernel skips them), as in an obstacle batch.
PairBatch<7> random_batch(Rng& rng, int n, bool far_run = false) {
  PairBatch<7> b(n);
  for (int k = 0; k < n; ++k) {
    double x = far_run && 3 * k >= n && 3 * k < 2 * n ? uniform(rng, 0.25, 0.6) : uniform(rng, -0.02, 0.6);
    if (k % 17 == 0) x = 1e-3;        // exactly at the floor
    if (k % 23 == 0) x = 0.25;        // exactly at a cutoff
    const double xd = k % 5 == 0 ? 0.0 : uniform(rng, -2.0, 1.0);
    b.row(b.push(x, xd, uniform(rng, -3.0, 3.0))) = random_mat<1, 7>(rng);
  }
  return b;
}

double rel(const Workspace<7>& a, const Workspace<7>& b) {
  double e = rel_err(a.M, b.M);
  e = std::max(e, rel_err(a.f_e, b.f_e));
  e = std::max(e, rel_err(a.g, b.g));
  e = std::max(e, rel_err(a.dpsi, b.dpsi));
  e = std::max(e, std::abs(a.L - b.L) / std::max(1.0, std::abs(b.L)));
  e = std::max(e, std::abs(a.psi - b.psi) / std::max(1.0, std::abs(b.psi)));
  return e;
}

}  // namespace

TEST_CASE("batched barrier terms equal the per-pair path (obstacle, self and limit parameters)", "[components][batch]") {
  Rng rng(1901);
  const ObstacleRepulsionParams op;
  const SelfRepulsionParams sp;
  const LimitRepulsionParams lp;
  const RepulsionParams* params[] = {&op, &sp, &lp};
  const JointState<7> ctx{Vec<7>::Zero(), Vec<7>::Zero()};
  for (const RepulsionParams* p : params) {
    BarrierParams forcing = p->forcing;
    forcing.cutoff = p->forcing_range;
    const BarrierTerm term(BarrierGeometry(BarrierPotential(p->barrier)), BarrierEnergy(p->metric, p->barrier.floor, p->activation));
    const BarrierPotential pot(forcing);
    for (int trial = 0; trial < 20; ++trial) {
      const PairBatch<7> b = random_batch(rng, 301 + 7 * trial, trial % 2 == 1);
      const PerElement<7> each{{}, &b};
      Workspace<7> w1, w2;
      w1.reset();
      w2.reset();
      pull(b, term).accumulate(ctx, w1);
      pull(b, pot).accumulate(ctx, w1);
      pull(each, term).accumulate(ctx, w2);
      pull(each, pot).accumulate(ctx, w2);
      REQUIRE(w2.L > 0);
      REQUIRE(w2.psi > 0);
      CHECK(rel(w1, w2) < 1e-12);
    }
  }
}

namespace fabrics::internal {
/// Worst errors of one instruction set's barrier packets against std:: (test/lanes_checks.inc).
struct LanesErrors {
  int lanes = 0;
  double worst = 0, worst_log = 0, smallest_e = 1, worst_exp = 0, far_exp = 0;
};
}  // namespace fabrics::internal
#define FABRICS_SIMD_KERNELS <lanes_checks.inc>
#include <fabrics/core/simd_foreach.hpp>

/// Each kernel set this binary compiled and this CPU runs, with its check_lanes.
static std::vector<std::pair<SimdLevel, internal::LanesErrors (*)(const BarrierParams&, const Eigen::ArrayXd&, const Eigen::ArrayXd&)>> lanes_sets() {
  std::vector<std::pair<SimdLevel, internal::LanesErrors (*)(const BarrierParams&, const Eigen::ArrayXd&, const Eigen::ArrayXd&)>> sets;
#if FABRICS_SIMD_BASE == 0
  sets.emplace_back(SimdLevel::kGeneric, &internal::simd_generic::check_lanes);
#endif
#if FABRICS_SIMD_HAS_SSE2
  sets.emplace_back(SimdLevel::kSse2, &internal::simd_sse2::check_lanes);
#endif
#if FABRICS_SIMD_HAS_AVX2
  if (simd_kernels() >= SimdLevel::kAvx2) sets.emplace_back(SimdLevel::kAvx2, &internal::simd_avx2::check_lanes);
#endif
#if FABRICS_SIMD_HAS_AVX512
  if (simd_kernels() >= SimdLevel::kAvx512) sets.emplace_back(SimdLevel::kAvx512, &internal::simd_avx512::check_lanes);
#endif
  return sets;
}

TEST_CASE("the vectorised barrier derivative and log1p match std:: over the whole range", "[components][batch]") {
  // every kernel set the binary carries and the CPU runs (core/simd.hpp), each against std::
  const auto sets = lanes_sets();
  REQUIRE(!sets.empty());
  for (const auto& [level, check] : sets)
    for (const BarrierParams& p : {ObstacleRepulsionParams().barrier, SelfRepulsionParams().forcing, LimitRepulsionParams().barrier}) {
      // below the floor, the ramp's whole range and beyond the cutoff; e^x over −708…0 and far below
      const Eigen::ArrayXd x = Eigen::ArrayXd::LinSpaced(4000, -0.05, 2.0);
      const Eigen::ArrayXd z = -Eigen::ArrayXd::LinSpaced(20000, 0.0, 708.0);
      const internal::LanesErrors r = check(p, x, z);
      INFO(simd_name(level) << " (" << r.lanes << " lanes)");
      std::printf("%s: exp_nonpositive on %d lanes: worst relative error %.2e over [-708, 0]\n", simd_name(level), r.lanes, r.worst_exp);
      CHECK(r.smallest_e < 1e-8);  // the sweep reaches the ramp's tail, where 1 + e rounds
      CHECK(r.worst < 1e-14);
      CHECK(r.worst_log < 1e-14);
      CHECK(r.worst_exp < 2e-15);
      CHECK(r.far_exp > 0.0);  // no underflow to 0 below −708
      CHECK(r.far_exp < 3.4e-308);
    }
  // log1p of tiny and edge arguments: relative accuracy where 1 + e rounds to 1
  for (const double e : {1e-300, 1e-17, 3e-16, 1e-9, 0.5, 1.0})
    CHECK(std::abs(internal::simd_build::log1p_unit(e) - std::log1p(e)) <= 1e-15 * std::log1p(e));
  CHECK(internal::simd_build::log1p_unit(0.0) == 0.0);
}

TEST_CASE("the guard's packet screen never drops a pair its exact test keeps", "[components][batch][guard]") {
  // guard_gather rejects most pairs on packets (internal::guard_screen) before the exact per-pair
  // test: the constraints it gathers must be exactly those of the exact test run on every pair, in
  // the same order, for batches with and without reliefs, odd sizes (every lane width has a tail)
  // and pairs right at the rejection boundary.
  Rng rng(77);
  const GuardParams p;
  const double dt = 1.0 / 60;
  int gathered = 0, boundary = 0;
  for (int t = 0; t < 60; ++t) {
    const int n = 1 + static_cast<int>(uniform(rng, 0, 300));
    PairBatch<7> b(n);
    const Vec<7> bound = random_mat<7, 1>(rng, 0.5, 20.0);
    for (int k = 0; k < n; ++k) {
      PairRelief r;
      if (t % 2 == 1 && k % 3 == 0) {  // relieved pairs: mapped distances, a clearance of their own
        r.slope = uniform(rng, 0.5, 2.0);
        r.offset = uniform(rng, 0.0, 0.2);
        r.bend = uniform(rng, -1.0, 1.0);
        r.keep = uniform(rng, 0.002, 0.02);
      }
      Eigen::Matrix<double, 1, 7> row = random_mat<1, 7>(rng);
      if (k % 29 == 0) row.setZero();  // a pair no joint moves
      const double xd = uniform(rng, -2.0, 1.0);
      double x = r.slope * uniform(rng, -0.01, 0.3) + r.offset;
      if (k % 7 == 0) {  // right at the boundary of the cheap rejection
        const double cap = (row.cwiseAbs().array() * bound.transpose().array()).sum();
        const double brake = p.brake_fraction * cap / r.slope, v = std::max(0.0, -xd / r.slope);
        const double reach = v * dt + 0.5 * v * v / brake + 0.5 * brake * dt * dt;
        x = r.slope * (reach + std::min(p.margin, r.keep)) + r.offset;
        ++boundary;
      }
      b.row(b.push(x, xd, uniform(rng, -3.0, 3.0), r)) = row;
    }
    ClearanceGuardData<7> got, want;
    got.reserve(n);
    want.reserve(n);
    guard_gather(got, b, dt, bound, p);
    // the exact test on every pair, with the capacities and norms guard_gather computed (left in the
    // batch's scratch: a sum in another order would move the boundary pairs by rounding)
    const Eigen::ArrayXd cap = b.scratch().s0.head(n), n2 = b.scratch().s1.head(n);
    for (int k = 0; k < n; ++k) {
      const double c = (b.row(k).cwiseAbs().array() * bound.transpose().array()).sum();
      CHECK(cap[k] == Approx(c).epsilon(1e-12).margin(1e-300));
    }
    for (int pass = 0; pass < 2; ++pass)
      for (int k = 0; k < n; ++k)
        if ((b.xd(k) < 0) == (pass == 0)) internal::guard_gather_one(want, b, k, cap[k], n2[k], dt, p);
    REQUIRE(got.pairs.size() == want.pairs.size());
    for (size_t i = 0; i < got.pairs.size(); ++i) {
      CHECK(got.pairs[i].row == want.pairs[i].row);
      CHECK(got.pairs[i].need == Approx(want.pairs[i].need).epsilon(1e-12).margin(1e-12));
    }
    gathered += static_cast<int>(got.pairs.size());
  }
  CHECK(gathered > 500);  // the batches put many pairs near contact
  CHECK(boundary > 500);
}

TEST_CASE("the batches' stored rows: whole padded packets, padding lanes 0, equal to the plain projections",
          "[components][batch]") {
  // PairBatch stores its rows row-major, padded to whole packets (PairBatch<N>::padded lanes); the
  // built-in repulsions write them whole from the tick's by-sphere Jacobians. The padding must stay
  // exactly 0 (the pullbacks and the guard read whole packets), and the by-sphere Jacobians must be
  // the sphere Jacobians of the kinematics pass.
  const RobotModel<7> panda = robots::panda();
  Rng rng(1907);
  World w;
  for (int i = 0; i < 6; ++i)
    w.add(Obstacle::box(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Isometry3d(Eigen::Translation3d(uniform(rng, 0.2, 0.7), uniform(rng, -0.5, 0.5),
                                                                                            uniform(rng, 0.1, 0.9)))));
  TickKinematics<7> tick(panda);
  tick.set_world(&w);
  ObstacleRepulsion<7> obstacles(panda, ObstacleRepulsionParams{});
  obstacles.reserve(w);
  SelfRepulsion<7> self(panda, SelfRepulsionParams{});
  LimitRepulsion<7> limits(panda, LimitRepulsionParams{});
  STATIC_REQUIRE(PairBatch<7>::padded == 8);
  STATIC_REQUIRE(PairBatch<6>::padded == 8);
  int rows = 0;
  double worst_projection = 0;
  for (int t = 0; t < 30; ++t) {
    tick.update(panda.configuration_at(random_mat<7, 1>(rng, 0.0, 1.0)), random_mat<7, 1>(rng, -2, 2));
    for (int s = 0; s < static_cast<int>(panda.spheres.size()); ++s) {
      const Eigen::Vector3d n = random_mat<3, 1>(rng, -1, 1);
      // the plain projection, from the kinematics pass's own sphere Jacobians
      const Eigen::Matrix<double, 1, 7> plain =
          n.x() * tick.kin.sphere_J[0].row(s) + n.y() * tick.kin.sphere_J[1].row(s) + n.z() * tick.kin.sphere_J[2].row(s);
      const PairBatch<7>::PaddedRow packed = tick.project_padded(n.x(), n.y(), n.z(), s);
      worst_projection = std::max(worst_projection, (packed.head<7>() - plain).norm());
      REQUIRE(packed[7] == 0.0);
    }
    obstacles.update(tick);
    self.update(tick);
    limits.update(tick);
    for (const PairBatch<7>* b : {&obstacles.pairs(), &self.pairs(), &limits.pairs()})
      for (int k = 0; k < b->size(); ++k, ++rows) {
        REQUIRE(b->padded_row(k)[7] == 0.0);
        REQUIRE(b->padded_row(k).head<7>() == b->row(k));
      }
  }
  CHECK(worst_projection < 1e-15);
  CHECK(rows > 1000);  // the batches were full: obstacle, self and limit pairs
}

TEST_CASE("a batch's reliefs: set where pushed, none elsewhere, across clears, appends and growth", "[components][batch]") {
  // PairBatch writes reliefs only for pairs pushed with one (the entries beyond its pairs hold
  // none's values) and overwrites a past tick's reliefs only where a later pair lands on them: a
  // pair never shows the relief of a past tick, whichever way it was pushed.
  const PairRelief none{};
  const PairRelief some{0.05, 1.5, 0.2, 0.004};
  auto same = [](const PairRelief& a, const PairRelief& b) {
    return a.offset == b.offset && a.slope == b.slope && a.bend == b.bend && a.keep == b.keep;
  };
  PairBatch<7> b(4), other(4);
  const double x[3] = {0.1, 0.2, 0.3}, xd[3] = {-1, 1, -1}, c[3] = {0, 0, 0};
  const int idx[3] = {0, 1, 2};
  const PairRelief rel[3] = {some, none, some};
  for (int tick = 0; tick < 3; ++tick) {
    b.clear();
    other.clear();
    const bool relieved = tick == 1;  // reliefs in the middle tick only
    b.push(0.4, -1.0, 0.0, relieved ? some : none);
    b.push_gathered(3, idx, x, xd, c, relieved ? rel : nullptr);
    other.push_gathered(3, idx, x, xd, c, relieved ? rel : nullptr);
    b.append(other);
    for (int k = 0; k < 12; ++k) b.push(0.05 * k, 0.5, 0.0);  // past the capacity: the batch grows
    REQUIRE(b.size() == 19);
    for (int k = 0; k < b.size(); ++k) {
      const bool has = relieved && (k == 0 || k == 1 || k == 3 || k == 4 || k == 6);
      INFO("tick " << tick << " pair " << k);
      CHECK(same(b.relief(k), has ? some : none));
      CHECK(b.relief_keeps()[k] == (has ? some.keep : none.keep));
    }
  }
  // growth with reliefs stored, after a relieved tick's clear: the kept reliefs move along, the
  // entries beyond are none
  PairBatch<7> g(2);
  g.push(0.1, -1.0, 0.0, some);
  g.push(0.1, -1.0, 0.0, some);
  g.clear();
  g.push(0.1, -1.0, 0.0, some);
  for (int k = 0; k < 6; ++k) g.push(0.1, 1.0, 0.0);  // past the capacity of 2
  REQUIRE(g.size() == 7);
  CHECK(same(g.relief(0), some));
  for (int k = 1; k < g.size(); ++k) CHECK(same(g.relief(k), none));
}

TEST_CASE("the obstacle batch holds exactly the sphere-obstacle pairs its rule selects, with and without the goal approach",
          "[world][components][batch]") {
  // A box is evaluated over the span of spheres of the links that pass the screen in one packet
  // pass (no gather; on AVX-512 builds 8 spheres a lane group, the last packet moved back inside the
  // arrays), other shapes sphere by sphere. Every pair the rule keeps (within the activation range
  // and approaching, or within the forcing range) must be there, the approaching ones first, each
  // group in order, with the distance, rate, J̇q̇ and row of the exact surface query; with a goal
  // configuration near the state, the relieved pairs carry the goal approach's map
  // (goal_approach_map) of those values, from the goal positions' clearances.
  const RobotModel<7> panda = robots::panda();
  Rng rng(405);
  const ObstacleRepulsionParams op;
  const GoalApproachParams& ap = op.approach;
  int kept = 0, relieved = 0;
  for (int t = 0; t < 80; ++t) {
    const bool with_goal = t % 2 == 1;
    World w;
    for (int k = 0; k < 6; ++k) {
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = Eigen::Vector3d(uniform(rng, 0.1, 0.7), uniform(rng, -0.5, 0.5), uniform(rng, 0.0, 0.9));
      X.linear() = Eigen::AngleAxisd(uniform(rng, -3, 3), random_mat<3, 1>(rng).normalized()).toRotationMatrix();
      Obstacle o = k % 3 == 2 ? Obstacle::capsule(0.05, 0.2, X) : Obstacle::box(random_mat<3, 1>(rng, 0.02, 0.3), X);
      if (k == 1) {  // a moving one: rates relative to its surface
        o.v_WO = random_mat<3, 1>(rng, -0.5, 0.5);
        o.w_WO = random_mat<3, 1>(rng, -1, 1);
      }
      w.add(o);
    }
    const Vec<7> q = panda.configuration_at(random_mat<7, 1>(rng, 0.0, 1.0)), qd = random_mat<7, 1>(rng, -1, 1);
    TickKinematics<7> tick(panda);
    tick.set_world(&w);
    tick.update(q, qd);
    ObstacleRepulsion<7> rep(panda, op);
    rep.reserve(w);
    KinematicsData<7> goal(panda);  // the goal configuration's sphere centres: a few cm from the state's
    if (with_goal) {
      const Vec<7> q_goal = q + random_mat<7, 1>(rng, -0.05, 0.05);
      rep.set_goal_configuration(q_goal);
      forward_kinematics(panda, goal, q_goal);
      sphere_kinematics(panda, goal);
    }
    rep.update(tick);
    const PairBatch<7>& b = rep.pairs();
    struct Want {
      double x, xd, jdq;
      Eigen::Matrix<double, 1, 7> row;
      double slope = 1.0, keep = std::numeric_limits<double>::infinity();  // the relief the guard reads
    };
    std::vector<Want> approaching, away;  // the batch lists the approaching pairs first, each group in order
    double closest = std::numeric_limits<double>::infinity();
    for (const Obstacle& o : w.obstacles()) {
      for (int s = 0; s < static_cast<int>(panda.spheres.size()); ++s) {
        if (panda.spheres[s].link < 0 && !op.base_spheres) continue;  // no joint moves the base's spheres: not repelled
        const double r = panda.spheres[s].radius;
        const Eigen::Vector3d c = tick.sphere_center(s);
        const PointDistance pd = o.distance(c);
        double x = pd.distance - r;
        closest = std::min(closest, x);
        const Eigen::Vector3d rel = tick.sphere_velocity(s) - o.velocity_at(c);
        double xd = pd.normal.dot(rel), jdq = pd.normal.dot(tick.sphere_accel(s)) + rel.dot(pd.hessian * rel), slope = 1.0;
        double keep = std::numeric_limits<double>::infinity();
        if (x < op.activation && rep.approach_weight(s) > 0) {  // relieved (ObstacleRepulsion::relieve, written out)
          const double g = o.distance(Eigen::Vector3d(goal.sphere_centers.row(s).transpose())).distance - r;
          const double lam = rep.approach_weight(s) * std::clamp((g + ap.contact_band) / (2 * ap.contact_band), 0.0, 1.0);
          const double knee = std::max(g, ap.min_clearance);
          const PairRelief m = goal_approach_map(x, xd, knee, lam * std::max(0.0, ap.reference - knee));
          x = m.slope * x + m.offset;
          xd = m.slope * xd;
          jdq = m.slope * jdq + m.bend;
          slope = m.slope;
          keep = std::max(g - ap.tolerance, ap.min_clearance) + (1.0 - lam) * ap.reference;
          relieved += slope != 1.0 || m.offset != 0.0;
        }
        if (!(x < op.activation) || (!(xd < 0) && !(x < op.forcing_range))) continue;
        Want want{x, xd, jdq, {}, slope, keep};
        tick.project(pd.normal, s, want.row);
        want.row *= slope;
        (xd < 0 ? approaching : away).push_back(want);
      }
    }
    REQUIRE(b.size() == static_cast<int>(approaching.size() + away.size()));
    CHECK(b.approach_end() == static_cast<int>(approaching.size()));
    approaching.insert(approaching.end(), away.begin(), away.end());
    for (int k = 0; k < b.size(); ++k) {
      CHECK(b.x(k) == Approx(approaching[k].x).margin(1e-12));
      CHECK(b.xd(k) == Approx(approaching[k].xd).margin(1e-12));
      CHECK(b.jdot_qdot(k) == Approx(approaching[k].jdq).epsilon(1e-12).margin(1e-12));
      CHECK((b.row(k) - approaching[k].row).norm() < 1e-12);
      CHECK(b.relief(k).slope == Approx(approaching[k].slope).epsilon(1e-12));
      if (std::isinf(approaching[k].keep))
        CHECK(std::isinf(b.relief(k).keep));
      else
        CHECK(b.relief(k).keep == Approx(approaching[k].keep).margin(1e-12));
    }
    if (closest < op.activation) CHECK(rep.min_clearance() == Approx(closest).margin(1e-12));
    kept += b.size();
  }
  CHECK(kept > 3000);  // the scenes put many pairs in range (6,671 when written)
  CHECK(relieved > 800);  // and the goal approach relieved many of them (1,994)
}

TEST_CASE("an obstacle component reused across moved boxes and new goals equals a fresh one", "[world][components][batch]") {
  // ObstacleRepulsion keeps each box's goal clearances between updates (per box pose and goal):
  // after a box moves, a new goal, or none, its batch must be the one a fresh component gives.
  const RobotModel<7> panda = robots::panda();
  Rng rng(406);
  const ObstacleRepulsionParams op;
  auto random_world = [&]() {
    World w;
    for (int k = 0; k < 5; ++k) {
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = Eigen::Vector3d(uniform(rng, 0.2, 0.6), uniform(rng, -0.4, 0.4), uniform(rng, 0.1, 0.8));
      X.linear() = Eigen::AngleAxisd(uniform(rng, -3, 3), random_mat<3, 1>(rng).normalized()).toRotationMatrix();
      w.add(Obstacle::box(random_mat<3, 1>(rng, 0.05, 0.3), X));
    }
    return w;
  };
  World w = random_world();
  ObstacleRepulsion<7> reused(panda, op);
  reused.reserve(w);
  TickKinematics<7> tick(panda);
  const Vec<7> q0 = panda.configuration_at(random_mat<7, 1>(rng, 0.2, 0.8));
  Vec<7> q_goal = q0 + random_mat<7, 1>(rng, -0.05, 0.05);
  reused.set_goal_configuration(q_goal);
  int relieved_steps = 0, compared = 0;
  for (int t = 0; t < 60; ++t) {
    if (t % 10 == 5) {  // one box moves (the same world edited between updates)
      World moved;
      for (int k = 0; k < static_cast<int>(w.size()); ++k) {
        Obstacle o = w.obstacles()[static_cast<size_t>(k)];
        if (k == t % 5) o.X_WO.translation() += random_mat<3, 1>(rng, -0.05, 0.05);
        moved.add(o);
      }
      w = moved;
    }
    if (t == 20) {  // a new goal
      q_goal = q0 + random_mat<7, 1>(rng, -0.05, 0.05);
      reused.set_goal_configuration(q_goal);
    }
    if (t == 30) w = random_world();  // another world, as many boxes
    if (t == 40) reused.clear_goal();
    if (t == 50) reused.set_goal_configuration(q_goal);
    tick.set_world(&w);
    const Vec<7> q = q0 + random_mat<7, 1>(rng, -0.02, 0.02), qd = random_mat<7, 1>(rng, -1, 1);
    tick.update(q, qd);
    ObstacleRepulsion<7> fresh(panda, op);
    fresh.reserve(w);
    if (t < 40 || t >= 50) fresh.set_goal_configuration(q_goal);
    reused.update(tick);
    fresh.update(tick);
    const PairBatch<7>&a = reused.pairs(), &b = fresh.pairs();
    REQUIRE(a.size() == b.size());
    bool any = false;
    for (int k = 0; k < a.size(); ++k) {
      CHECK(a.x(k) == b.x(k));
      CHECK(a.xd(k) == b.xd(k));
      CHECK(a.jdot_qdot(k) == b.jdot_qdot(k));
      CHECK(a.row(k) == b.row(k));
      const PairRelief ra = a.relief(k), rb = b.relief(k);
      CHECK((ra.offset == rb.offset && ra.slope == rb.slope && ra.bend == rb.bend && ra.keep == rb.keep));
      any |= ra.slope != 1.0 || ra.offset != 0.0;
      ++compared;
    }
    relieved_steps += any;
  }
  CHECK(compared > 500);        // the boxes are near the arm
  CHECK(relieved_steps >= 20);  // and the goal approach acted on many of the steps with a goal
}

TEST_CASE("the batch rule's selection keeps exactly the pairs of the per-pair rule, in order", "[components][batch]") {
  // internal::select_pairs (BarrierPairs::add_all): 8 candidates at a time on AVX-512 builds, one
  // at a time elsewhere; every count from 0 to 40 (whole lane groups and tails), NaN distances and
  // rates (never kept where the rule's comparisons fail), both list modes.
  Rng rng(77);
  const double act = 0.5, range = 0.25;
  for (int n = 0; n <= 40; ++n)
    for (const bool partition : {true, false}) {
      std::vector<double> x(static_cast<size_t>(n)), xd(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) {
        x[i] = uniform(rng, -0.05, 0.7);
        xd[i] = i % 7 == 3 ? 0.0 : uniform(rng, -1.0, 1.0);
        if (i % 11 == 5) x[i] = std::numeric_limits<double>::quiet_NaN();
        if (i % 13 == 6) xd[i] = std::numeric_limits<double>::quiet_NaN();
      }
      std::vector<int> want1, want2;
      int want_approaching = 0;
      for (int i = 0; i < n; ++i) {
        const bool closing = xd[i] < 0;
        if (!(x[i] < act) || (!closing && !(x[i] < range))) continue;
        want_approaching += closing;
        (closing || !partition ? want1 : want2).push_back(i);
      }
      std::vector<int> sel(2 * static_cast<size_t>(n) + 1, -1);
      int n1 = -1, n2 = -1;
      const int approaching = FABRICS_SIMD_CALL(select_pairs, n, x.data(), xd.data(), act, range, partition, sel.data(), sel.data() + n, n1, n2);
      CHECK(approaching == want_approaching);
      REQUIRE(n1 == static_cast<int>(want1.size()));
      REQUIRE(n2 == static_cast<int>(want2.size()));
      CHECK(std::equal(want1.begin(), want1.end(), sel.begin()));
      CHECK(std::equal(want2.begin(), want2.end(), sel.begin() + n));
    }
}

TEST_CASE("the self batch holds exactly the sphere pairs its rule selects", "[world][components][batch]") {
  // The self pass screens link pairs, gathers the pairs in range in blocks of 8 and evaluates them
  // in one branch-free pass of whole packets; its rows skip the joints both links share (they move
  // the pair rigidly).
  // Every pair the rule keeps must be there, grouped by link pair, the approaching ones first,
  // with the distance, rate, J̇q̇ and row of the plain per-pair formulas.
  const RobotModel<7> panda = robots::panda();
  Rng rng(406);
  const SelfRepulsionParams sp;
  std::vector<std::pair<int, int>> sorted = panda.self_pairs;  // the component's order: by link pair
  auto key = [&](const std::pair<int, int>& q) {
    const int a = panda.spheres[q.first].link, b = panda.spheres[q.second].link;
    return std::make_pair(std::min(a, b), std::max(a, b));
  };
  std::stable_sort(sorted.begin(), sorted.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
  int kept = 0, approaching_total = 0;
  for (int t = 0; t < 40; ++t) {
    const Vec<7> q = panda.configuration_at(random_mat<7, 1>(rng, 0.0, 1.0)), qd = random_mat<7, 1>(rng, -2, 2);
    TickKinematics<7> tick(panda);
    tick.update(q, qd);
    SelfRepulsion<7> rep(panda, sp);
    rep.update(tick);
    const PairBatch<7>& b = rep.pairs();
    struct Want {
      double x, xd, jdq;
      Eigen::Matrix<double, 1, 7> row;
    };
    // A pair whose rate is 0 to rounding (spheres on the first joint's axis, say) is approaching
    // or not by the last bit of its rate: such pairs are left out of the comparison.
    auto tie = [](double xd) { return std::abs(xd) < 1e-12; };
    std::vector<Want> approaching, away;
    double closest = std::numeric_limits<double>::infinity();
    for (const auto& [a, c] : sorted) {
      const Eigen::Vector3d delta = tick.sphere_center(a) - tick.sphere_center(c);
      const double rho = delta.norm();
      const double x = rho - panda.spheres[a].radius - panda.spheres[c].radius;
      closest = std::min(closest, x);
      const Eigen::Vector3d n = delta / rho, dv = tick.sphere_velocity(a) - tick.sphere_velocity(c);
      const double xd = n.dot(dv);
      if (tie(xd) || !(x < sp.activation) || (!(xd < 0) && !(x < sp.forcing_range))) continue;
      Want want{x, xd, n.dot(tick.sphere_accel(a) - tick.sphere_accel(c)) + (dv.squaredNorm() - xd * xd) / rho, {}};
      tick.project(n, a, c, want.row);
      (xd < 0 ? approaching : away).push_back(want);
    }
    std::vector<int> got;  // the batch's rows, ties left out
    int got_approaching = 0;
    for (int k = 0; k < b.size(); ++k) {
      if (tie(b.xd(k))) continue;
      got.push_back(k);
      got_approaching += k < b.approach_end();
    }
    REQUIRE(got.size() == approaching.size() + away.size());
    CHECK(got_approaching == static_cast<int>(approaching.size()));
    approaching_total += static_cast<int>(approaching.size());
    approaching.insert(approaching.end(), away.begin(), away.end());
    for (size_t g = 0; g < got.size(); ++g) {
      const int k = got[g];
      CHECK(b.x(k) == Approx(approaching[g].x).margin(1e-12));
      CHECK(b.xd(k) == Approx(approaching[g].xd).margin(1e-12));
      CHECK(b.jdot_qdot(k) == Approx(approaching[g].jdq).epsilon(1e-12).margin(1e-12));
      CHECK((b.row(k) - approaching[g].row).norm() < 1e-12);
    }
    // the least distance of any pair (the screen skips only link pairs whose spheres are all
    // beyond the activation range)
    if (closest < sp.activation) CHECK(rep.min_clearance() == Approx(closest).margin(1e-12));
    kept += b.size();
  }
  CHECK(kept > 1000);  // random configurations fold the arm: many pairs in range
  CHECK(approaching_total > 300);
}
