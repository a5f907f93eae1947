// The controller's parts alone: the limit algorithms (the (Mₑ + αI) rule, the joint box) and the
// clearance guard on random inputs, a user's component (examples/custom_term) in the default
// composition, and retargeting after a posture. The batched barrier kernels are in test_batch.cpp.
#include "controller_common.hpp"

#include "../examples/custom_term/plane_barrier.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/world/collision.hpp>

#include <catch2/catch.hpp>

#include <cstdio>

using namespace fabrics;
using namespace fabrics::test;

TEST_CASE("limit_acceleration: inside the bound, alpha bracketed as documented", "[components][limits]") {
  Rng rng(1801);
  int limited = 0, trials = 0;
  for (int t = 0; t < 500; ++t) {
    const Mat<7, 7> M = random_spd<7>(rng, 1e-3) * uniform(rng, 0.01, 10.0);
    const Vec<7> f = random_mat<7, 1>(rng, -50, 50);
    const Vec<7> bound = random_mat<7, 1>(rng, 0.5, 20.0);
    const LimitedAcceleration<7> r = limit_acceleration(M, f, bound);
    REQUIRE(r.qdd.allFinite());
    CHECK((r.qdd.cwiseAbs() - bound).maxCoeff() <= 1e-12);
    const Vec<7> free = -M.llt().solve(f);
    if (r.alpha == 0) {
      CHECK(rel_err(r.qdd, free) < 1e-12);
      continue;
    }
    ++limited;
    trials += r.trials;
    CHECK((free.cwiseAbs() - bound).maxCoeff() > 0);  // it limited only because it had to
    // just below the returned α the acceleration is outside the bound
    const Vec<7> below = -(M + r.alpha * (1 - 1e-8) * Mat<7, 7>::Identity()).llt().solve(f);
    CHECK((below.cwiseAbs() - bound).maxCoeff() > -1e-9);
  }
  CHECK(limited > 100);
  // an indefinite Mₑ (no factor at α = 0): an α past −λ_min, and the acceleration inside the bound
  Mat<7, 7> Mi = Mat<7, 7>::Identity();
  Mi(2, 2) = -0.3;
  const Vec<7> ones = Vec<7>::Ones();
  for (const Vec<7>& f : {Vec<7>(Vec<7>::Zero()), Vec<7>(Vec<7>::Constant(0.5))}) {
    const LimitedAcceleration<7> r = limit_acceleration(Mi, f, ones);
    REQUIRE(r.qdd.allFinite());
    CHECK(r.alpha > 0.3);
    CHECK((r.qdd.cwiseAbs() - ones).maxCoeff() <= 1e-12);
  }
  // the secant search: a bisection to the same 1e-9 bracket from [0, ‖f‖/min bound] takes 30-odd trials
  CHECK(static_cast<double>(trials) / limited < 15.0);
}

TEST_CASE("SmallLDLT: solves shifted SPD systems like Eigen's LLT, refuses indefinite ones", "[components][limits]") {
  Rng rng(1804);
  for (int t = 0; t < 200; ++t) {
    const Mat<7, 7> M = random_spd<7>(rng, 1e-3) * uniform(rng, 0.01, 10.0);
    const Vec<7> b = random_mat<7, 1>(rng, -50, 50);
    const double shift = t % 2 ? uniform(rng, 0.0, 5.0) : 0.0;
    const Mat<7, 7> A = M + shift * Mat<7, 7>::Identity();
    internal::SmallLDLT<7> f;
    REQUIRE(f.compute(M, shift));
    const Vec<7> x = f.solve(b);
    CHECK(rel_err(x, Vec<7>(A.llt().solve(b))) < 1e-9);
    CHECK((A * x - b).norm() <= 1e-10 * (A.norm() * x.norm() + b.norm()));
    // an eigenvalue pushed below 0 (by more than rounding): no factor
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat<7, 7>>(M).eigenvalues()[0];
    CHECK_FALSE(f.compute(M, -lmin - 1e-6 * M.norm()));
  }
  internal::SmallLDLT<6> f6;
  CHECK_FALSE(f6.compute(Mat<6, 6>::Zero()));
  Mat<6, 6> nan = Mat<6, 6>::Identity();
  nan(3, 3) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(f6.compute(nan));
}

TEST_CASE("joint_box: every acceleration in the box keeps the next state inside the limits with room to brake",
          "[components][limits]") {
  const RobotModel<7>& m = bundled_panda();
  Rng rng(1802);
  const Vec<7> bound = acceleration_bound(m, kDt);
  for (int t = 0; t < 2000; ++t) {
    Vec<7> q, qd;
    for (int j = 0; j < 7; ++j) {
      q[j] = uniform(rng, m.q_min[j] + 0.01, m.q_max[j] - 0.01);
      qd[j] = uniform(rng, -0.9, 0.9) * m.qd_max[j];
    }
    Vec<7> lo, hi;
    joint_box(m, q, qd, kDt, bound, Vec<7>(0.9 * m.qd_max), lo, hi);
    REQUIRE((lo.array() <= hi.array()).all());
    CHECK((hi.cwiseAbs() - bound).maxCoeff() <= 1e-12);
    CHECK((lo.cwiseAbs() - bound).maxCoeff() <= 1e-12);
    // a state that can still brake: always taking the box's edge toward a limit never passes it
    bool can_brake = true;
    for (int j = 0; j < 7; ++j)
      can_brake &= qd[j] * qd[j] / (2 * 0.9 * bound[j]) < (qd[j] > 0 ? m.q_max[j] - q[j] : q[j] - m.q_min[j]) - 0.02;
    if (!can_brake) continue;
    for (int side = 0; side < 2; ++side) {
      Vec<7> qs = q, vs = qd;
      for (int k = 0; k < 400; ++k) {
        joint_box(m, qs, vs, kDt, bound, Vec<7>(0.9 * m.qd_max), lo, hi);
        const Vec<7> a = side ? hi : lo;
        qs += kDt * vs + 0.5 * kDt * kDt * a;
        vs += kDt * a;
        CHECK((qs - m.q_max).maxCoeff() <= 1e-9);
        CHECK((m.q_min - qs).maxCoeff() <= 1e-9);
        CHECK((vs.cwiseAbs() - 0.9 * m.qd_max).maxCoeff() <= 1e-9);
      }
    }
  }
}

TEST_CASE("clearance guard: satisfiable constraints are met, infeasible ones handled inside the box", "[components][guard]") {
  Rng rng(1803);
  const Vec<7> bound = Vec<7>::Constant(10.0);
  const Vec<7> lo = -bound, hi = bound;
  GuardParams gp;
  int feasible_met = 0, feasible = 0;
  for (int t = 0; t < 300; ++t) {
    const int K = 1 + t % 4;
    PairBatch<7> b(K);
    // constraints J q̈ ≥ need with a known strictly feasible point a* inside the box
    const Vec<7> astar = random_mat<7, 1>(rng, -5, 5);
    for (int k = 0; k < K; ++k) b.row(b.push(0.005, -0.5, 0.0)) = random_mat<1, 7>(rng);
    ClearanceGuardData<7> data;
    data.reserve(K);
    guard_gather(data, b, kDt, bound, gp);
    REQUIRE(static_cast<int>(data.pairs.size()) == K);  // all near contact and approaching
    for (int k = 0; k < K; ++k) data.pairs[k].need = b.row(k).dot(astar.transpose()) - 0.5;  // a* clears each by 0.5
    Vec<7> a = random_mat<7, 1>(rng, -10, 10);
    GuardParams many = gp;
    many.sweeps = 200;
    guard_project(data, lo, hi, many, a);
    double worst = 0;
    for (int k = 0; k < K; ++k) worst = std::max(worst, data.pairs[k].need - b.row(k).dot(a.transpose()));
    ++feasible;
    const bool inside_box = (a.cwiseAbs() - bound).maxCoeff() <= 1e-12;
    CHECK(inside_box);
    if (worst <= 1e-6) ++feasible_met;
  }
  // alternating projections between half-spaces with a common interior point and the box converge
  CHECK(feasible_met >= feasible * 98 / 100);
  // infeasible: two opposite constraints; the result stays finite and inside the box
  PairBatch<7> b(2);
  b.row(b.push(0.0, -1.0, 0.0)) = Mat<1, 7>::Ones();
  b.row(b.push(0.0, -1.0, 0.0)) = -Mat<1, 7>::Ones();
  ClearanceGuardData<7> data;
  data.reserve(2);
  guard_gather(data, b, kDt, bound, gp);
  REQUIRE(data.pairs.size() == 2);
  data.pairs[0].need = 5.0;
  data.pairs[1].need = 5.0;  // J a ≥ 5 and −J a ≥ 5: impossible
  Vec<7> a = Vec<7>::Zero();
  guard_project(data, lo, hi, gp, a);
  CHECK(a.allFinite());
  CHECK((a.cwiseAbs() - bound).maxCoeff() <= 1e-12);
}

TEST_CASE("a user's component: the plane barrier is never crossed and the fabric still reaches", "[components][custom]") {
  const RobotModel<7>& m = bundled_panda();
  example::PlaneBarrier<7>::Params table;
  table.offset = 0.25;
  KinematicsData<7> kin(m);
  // below the plane: the default fabric goes there, the one with the plane stops above it
  const Eigen::Isometry3d low = down({0.5, 0.1, 0.2});
  double lowest_plain = 1e9, lowest_plane = 1e9;
  for (int with = 0; with < 2; ++with) {
    FabricController<7, example::PlaneBarrier<7>> fabric(m, FabricParams{}, table);
    FabricController<7> plain(m);
    fabric.set_goal(low);
    plain.set_goal(low);
    FabricState<7> s{m.q_neutral};
    for (int k = 0; k < 10 * 60; ++k) {
      s = with ? fabric.step(s, kDt) : plain.step(s, kDt);
      forward_kinematics(m, kin, s.q);
      sphere_kinematics(m, kin);
      double lowest = 1e9;
      for (int i = 0; i < kin.sphere_centers.rows(); ++i)
        if (m.spheres[i].link >= table.first_link) lowest = std::min(lowest, kin.sphere_centers(i, 2) - m.spheres[i].radius - table.offset);
      (with ? lowest_plane : lowest_plain) = std::min(with ? lowest_plane : lowest_plain, lowest);
    }
  }
  std::printf("plane barrier: lowest sphere %.4f m below/above the plane without it, %.4f m with it\n", lowest_plain, lowest_plane);
  CHECK(lowest_plain < -0.02);  // the goal lies below the plane: without the term the arm crosses it
  CHECK(lowest_plane > 0.0);    // with it, never
  // above the plane: still reached
  const Eigen::Isometry3d high = down({0.5, 0.1, 0.45});
  FabricController<7, example::PlaneBarrier<7>> fabric(m, FabricParams{}, table);
  fabric.set_goal(high);
  FabricState<7> s{m.q_neutral};
  bool reached = false;
  for (int k = 0; k < 10 * 60 && !reached; ++k) {
    s = fabric.step(s, kDt);
    reached = at_goal(ee_pose(m, s.q), high);
  }
  CHECK(reached);
  CHECK_THROWS_WITH((FabricController<7, example::PlaneBarrier<7>>(m, FabricParams{}, [] {
                      example::PlaneBarrier<7>::Params p;
                      p.normal.setZero();
                      return p;
                    }())),
                    Catch::Contains("normal"));
}

TEST_CASE("retargeting after a posture: a controller sent to A with a posture then to B reaches B as often as a fresh one",
          "[components][posture]") {
  const RobotModel<7>& m = bundled_panda();
  Rng rng(1805);
  CollisionChecker<7> cc(m);
  KinematicsData<7> kin(m);
  auto random_goal = [&] {
    random_free_configuration(rng, cc, kin);
    return frame_pose(m, kin, m.tip_frame);
  };
  auto run = [&](FabricController<7>& c, FabricState<7>& s, const Eigen::Isometry3d& G, int ticks) {
    for (int k = 0; k < ticks; ++k) {
      s = c.step(s, kDt);
      if (at_goal(ee_pose(m, s.q), G) && s.qd.norm() < 0.05) return true;
    }
    return false;
  };
  int retargeted = 0, fresh = 0;
  const int pairs = sized(60, 12);  // 12 under the sanitizers
  for (int i = 0; i < pairs; ++i) {
    const Eigen::Isometry3d A = random_goal(), B = random_goal();
    FabricController<7> c(m);
    FabricState<7> s{m.q_neutral};
    (void)c.set_goal_with_posture(A, s.q);
    (void)run(c, s, A, 6 * 60);
    const FabricState<7> at_a = s;
    c.set_goal(B);
    CHECK_FALSE(c.joint().has_posture());
    retargeted += run(c, s, B, 10 * 60);
    FabricController<7> f(m);
    FabricState<7> s2 = at_a;
    f.set_goal(B);
    fresh += run(f, s2, B, 10 * 60);
  }
  std::printf("retargeting: %d of %d reached B after a posture for A, %d from a fresh controller\n", retargeted, pairs, fresh);
  CHECK(fresh > pairs / 4);
  CHECK(retargeted >= fresh - 2);
}
