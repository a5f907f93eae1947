// World geometry: analytic signed distances, normals and Hessians of every primitive against
// brute-force surface sampling and finite differences; FCL collision checks against the analytic
// distances; the obstacle-pair task maps against finite differences.
#include "robot_common.hpp"

#include <fabrics/components/components.hpp>
#include <fabrics/robots/robots.hpp>
#include <fabrics/world/collision.hpp>

#include <catch2/catch.hpp>

using namespace fabrics;
using namespace fabrics::test;

namespace {

/// Dense samples of an obstacle's surface, in the world frame.
std::vector<Eigen::Vector3d> surface_samples(const Obstacle& o, int n) {
  std::vector<Eigen::Vector3d> pts;
  auto add = [&](const Eigen::Vector3d& p) { pts.push_back(o.X_WO * p); };
  const double r = o.radius, hl = 0.5 * o.length;
  switch (o.type) {
    case ShapeType::kSphere:
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j < 2 * n; ++j) {
          const double th = M_PI * i / n, ph = M_PI * j / n;
          add(r * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        }
      break;
    case ShapeType::kBox: {
      const Eigen::Vector3d h = 0.5 * o.size;
      for (int f = 0; f < 3; ++f)
        for (int sgn = -1; sgn <= 1; sgn += 2)
          for (int i = 0; i <= n; ++i)
            for (int j = 0; j <= n; ++j) {
              Eigen::Vector3d p;
              const int a = (f + 1) % 3, b = (f + 2) % 3;
              p[f] = sgn * h[f];
              p[a] = -h[a] + 2 * h[a] * i / n;
              p[b] = -h[b] + 2 * h[b] * j / n;
              add(p);
            }
      break;
    }
    case ShapeType::kCylinder:
      for (int j = 0; j < 2 * n; ++j) {
        const double ph = M_PI * j / n;
        for (int i = 0; i <= n; ++i) add(Eigen::Vector3d(r * std::cos(ph), r * std::sin(ph), -hl + 2 * hl * i / n));
        for (int i = 0; i <= n; ++i)
          for (int sgn = -1; sgn <= 1; sgn += 2) add(Eigen::Vector3d(r * i / n * std::cos(ph), r * i / n * std::sin(ph), sgn * hl));
      }
      break;
    case ShapeType::kCapsule:
      for (int j = 0; j < 2 * n; ++j) {
        const double ph = M_PI * j / n;
        for (int i = 0; i <= n; ++i) add(Eigen::Vector3d(r * std::cos(ph), r * std::sin(ph), -hl + 2 * hl * i / n));
        for (int i = 0; i <= n / 2; ++i) {
          const double th = M_PI * i / n;
          for (int sgn = -1; sgn <= 1; sgn += 2)
            add(Eigen::Vector3d(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), sgn * (hl + r * std::cos(th))));
        }
      }
      break;
  }
  return pts;
}

bool inside(const Obstacle& o, const Eigen::Vector3d& pw) {
  const Eigen::Vector3d p = o.X_WO.inverse() * pw;
  switch (o.type) {
    case ShapeType::kSphere: return p.norm() < o.radius;
    case ShapeType::kBox: return (p.cwiseAbs() - 0.5 * o.size).maxCoeff() < 0;
    case ShapeType::kCylinder: return std::hypot(p.x(), p.y()) < o.radius && std::abs(p.z()) < 0.5 * o.length;
    default: {
      const double z = std::clamp(p.z(), -0.5 * o.length, 0.5 * o.length);
      return (p - Eigen::Vector3d(0, 0, z)).norm() < o.radius;
    }
  }
}

std::vector<Obstacle> test_obstacles(Rng& rng) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Quaterniond(random_mat<4, 1>(rng)).normalized().toRotationMatrix();
  X.translation() = random_mat<3, 1>(rng, -0.3, 0.3);
  return {Obstacle::sphere(0.2, X.translation()), Obstacle::box(Eigen::Vector3d(0.3, 0.2, 0.5), X),
          Obstacle::cylinder(0.15, 0.4, X), Obstacle::capsule(0.1, 0.3, X)};
}

/// Places \p m's spheres in \p kin at a configuration drawn uniformly within the joint limits.
void place_randomly(const RobotModel<7>& m, KinematicsData<7>& kin, Rng& rng) {
  Vec<7> q;
  for (int i = 0; i < 7; ++i) q[i] = uniform(rng, m.q_min[i], m.q_max[i]);
  forward_kinematics(m, kin, q);
  sphere_kinematics(m, kin);
}

}  // namespace

TEST_CASE("signed distances agree with brute-force surface sampling", "[world][distance]") {
  Rng rng(401);
  for (const Obstacle& o : test_obstacles(rng)) {
    const auto surface = surface_samples(o, 60);
    for (int t = 0; t < 100; ++t) {
      const Eigen::Vector3d p = o.X_WO.translation() + random_mat<3, 1>(rng, -0.6, 0.6);
      double best = 1e9;
      for (const auto& s : surface) best = std::min(best, (s - p).norm());
      const PointDistance pd = o.distance(p);
      CHECK(std::abs(std::abs(pd.distance) - best) < 0.012);  // sampling resolution
      CHECK((pd.distance < 0) == inside(o, p));
      CHECK(std::abs((pd.closest - p).norm() - std::abs(pd.distance)) < 1e-9);
      CHECK(std::abs(o.distance(pd.closest).distance) < 1e-9);  // the closest point is on the surface
    }
  }
}

TEST_CASE("distance normals and Hessians agree with finite differences", "[world][distance]") {
  Rng rng(402);
  for (const Obstacle& o : test_obstacles(rng)) {
    int checked = 0;
    for (int t = 0; t < 200; ++t) {
      const Eigen::Vector3d p = o.X_WO.translation() + random_mat<3, 1>(rng, -0.7, 0.7);
      const PointDistance pd = o.distance(p);
      if (pd.distance < 0.02) continue;  // outside, away from the surface (the SDF is smooth there)
      Eigen::Vector3d g;
      Eigen::Matrix3d H;
      const double h = 1e-6;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(k);
        const PointDistance a = o.distance(p + e), b = o.distance(p - e);
        g[k] = (a.distance - b.distance) / (2 * h);
        H.col(k) = (a.normal - b.normal) / (2 * h);
      }
      // Skip points whose closest feature changes within the stencil (normal jumps).
      if ((o.distance(p + 1e-4 * Eigen::Vector3d::Ones()).hessian - pd.hessian).norm() > 1e-2 * (1 + pd.hessian.norm())) continue;
      CHECK(rel_err(g, pd.normal) < 1e-6);
      CHECK((H - pd.hessian).norm() < 1e-4 * (1 + pd.hessian.norm()));
      ++checked;
    }
    CHECK(checked > 50);
  }
}

TEST_CASE("the barrier's surface query and the plain signed distance agree with the full distance", "[world][distance]") {
  Rng rng(403);
  for (const Obstacle& o : test_obstacles(rng)) {
    for (int t = 0; t < 2000; ++t) {
      // random points fall inside and in the face, edge and corner regions; every fourth box point
      // lies just inside one face plane
      Eigen::Vector3d local = random_mat<3, 1>(rng, -0.6, 0.6);
      if (o.type == ShapeType::kBox && t % 4 == 0) local[t % 3] = 0.5 * o.size[t % 3] * (t % 8 == 0 ? 1 : -1) * 0.999;
      const Eigen::Vector3d p = o.X_WO * local;
      const Eigen::Vector3d v = random_mat<3, 1>(rng, -2, 2);
      const PointDistance pd = o.distance(p);
      const SurfaceQuery sq = o.surface(p, v);
      REQUIRE(sq.full);
      CHECK(o.signed_distance(p) == Approx(pd.distance).margin(1e-12));
      CHECK(sq.distance == Approx(pd.distance).margin(1e-12));
      CHECK((sq.normal - pd.normal).norm() < 1e-12);
      CHECK(sq.curvature == Approx(v.dot(pd.hessian * v)).margin(1e-9));
      const SurfaceQuery cut = o.surface(p, v, pd.distance - 1e-9);  // beyond `within`: the distance only
      CHECK_FALSE(cut.full);
      CHECK(cut.distance == Approx(pd.distance).margin(1e-12));
    }
  }
}

TEST_CASE("moving obstacles advance with their twist", "[world]") {
  Obstacle o = Obstacle::box(Eigen::Vector3d(0.1, 0.1, 0.1), Eigen::Isometry3d::Identity());
  o.v_WO = Eigen::Vector3d(0.5, 0, 0);
  o.w_WO = Eigen::Vector3d(0, 0, 1.0);
  World w;
  w.add(o);
  for (int i = 0; i < 100; ++i) w.advance(0.01);
  CHECK(w.obstacles()[0].X_WO.translation().x() == Approx(0.5));
  CHECK(Eigen::AngleAxisd(w.obstacles()[0].X_WO.linear()).angle() == Approx(1.0));
  CHECK(w.time() == Approx(1.0));
  CHECK_THROWS_WITH(w.add(Obstacle::sphere(std::nan(""), Eigen::Vector3d::Zero())), Catch::Contains("obstacle 1"));
  CHECK_THROWS_WITH(w.add(Obstacle::box(Eigen::Vector3d(-1, 1, 1), Eigen::Isometry3d::Identity())), Catch::Contains("size"));
}

TEST_CASE("FCL collision checks agree with the analytic distances", "[world][collision]") {
  const RobotModel<7> panda = robots::panda();
  CollisionChecker<7> checker(panda);
  KinematicsData<7> kin(panda);
  Rng rng(403);
  int hits = 0, misses = 0;
  for (int t = 0; t < 200; ++t) {
    place_randomly(panda, kin, rng);
    World w;
    for (const Obstacle& o : test_obstacles(rng)) {
      Obstacle moved = o;
      moved.X_WO.translation() += Eigen::Vector3d(0.4, 0, 0.4);
      w.add(moved);
    }
    bool analytic = false;
    for (size_t s = 0; s < panda.spheres.size(); ++s)
      analytic |= w.distance(kin.sphere_centers.row(s).transpose()) < panda.spheres[s].radius - 1e-6;
    const bool fcl = checker.check_world(kin, w).world_contacts > 0;
    CHECK(fcl == analytic);
    (fcl ? hits : misses)++;
  }
  CHECK(hits > 10);
  CHECK(misses > 10);
}

TEST_CASE("the collision checker's broad phases drop no contact", "[world][collision]") {
  // CollisionChecker screens links by bounding spheres, then spheres by the obstacles' boxes, before
  // FCL: its counts must be those of every pair tested on its own (the analytic distances, up to a
  // band of 1e-7 m where FCL and the analytic value may differ), and its first contact the first
  // such pair, with the base counted or not and a link allowed to touch an obstacle.
  const RobotModel<7> panda = robots::panda();
  Rng rng(404);
  int world_hits = 0, self_hits = 0;
  for (int t = 0; t < 300; ++t) {
    const CollisionOptions options{t % 2 == 1};
    const CollisionChecker<7> checker(panda, options);
    KinematicsData<7> kin(panda);
    place_randomly(panda, kin, rng);
    World w;
    for (const Obstacle& o : test_obstacles(rng)) {
      Obstacle moved = o;
      moved.X_WO.translation() += random_mat<3, 1>(rng, -0.2, 0.6);
      if (t % 3 == 0) moved.allow_contact(static_cast<int>(uniform(rng, -1, 7)));
      w.add(moved);
    }
    const double band = 1e-7;
    int sure = 0, possible = 0, first_o = -1, first_s = -1;  // pairs that surely / may touch; the first that may
    for (int o = 0; o < w.size(); ++o)
      for (int s = 0; s < static_cast<int>(panda.spheres.size()); ++s) {
        if (!options.counts(w.obstacles()[o], panda.spheres[s].link)) continue;
        const double x = w.obstacles()[o].signed_distance(kin.sphere_centers.row(s).transpose()) - panda.spheres[s].radius;
        sure += x < -band;
        if (x <= band) {
          if (first_o < 0) {
            first_o = o;
            first_s = s;
          }
          ++possible;
        }
      }
    const CollisionReport world = checker.check_world(kin, w);
    CHECK(world.world_contacts >= sure);
    CHECK(world.world_contacts <= possible);
    if (sure > 0 && world.world_contacts == possible) {  // no pair in the band: the first contact is the first pair
      CHECK(world.first_obstacle == first_o);
      CHECK(world.first_sphere == first_s);
    }
    world_hits += world.world_contacts;
    int self_sure = 0, self_possible = 0, first_a = -1, first_b = -1;
    for (const auto& [a, b] : panda.self_pairs) {
      const double x = (kin.sphere_centers.row(a) - kin.sphere_centers.row(b)).norm() - panda.spheres[a].radius - panda.spheres[b].radius;
      self_sure += x < -band;
      if (x <= band) {
        if (first_a < 0) {
          first_a = a;
          first_b = b;
        }
        ++self_possible;
      }
    }
    const CollisionReport self = checker.check_self(kin);
    CHECK(self.self_contacts >= self_sure);
    CHECK(self.self_contacts <= self_possible);
    if (self_sure > 0 && self.self_contacts == self_possible) {
      CHECK(self.first_self_a == first_a);
      CHECK(self.first_self_b == first_b);
    }
    self_hits += self.self_contacts;
  }
  CHECK(world_hits > 1000);  // the scenes put many spheres in contact (2,458 when written)
  CHECK(self_hits > 50);  // and random configurations fold the arm onto itself (107)
}

TEST_CASE("obstacle, self and limit distance maps agree with finite differences", "[world][components]") {
  const RobotModel<7> panda = robots::panda();
  World w;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.5, 0.1, 0.4);
  X.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  w.add(Obstacle::box(Eigen::Vector3d(0.1, 0.3, 0.2), X));
  w.add(Obstacle::cylinder(0.05, 0.3, X * Eigen::Translation3d(0, 0.3, 0)));
  w.add(Obstacle::capsule(0.05, 0.2, X * Eigen::Translation3d(0, -0.3, 0)));
  w.add(Obstacle::sphere(0.08, Eigen::Vector3d(0.3, -0.3, 0.5)));
  ObstacleRepulsionParams op;
  op.activation = 5.0;  // every pair active, so the pair lists match at ±h
  op.forcing_range = 10.0;  // every pair also in the forcing range, which keeps moving-away pairs
  SelfRepulsionParams sp;
  sp.activation = 5.0;
  sp.forcing_range = 10.0;
  LimitRepulsionParams lp;
  lp.activation = 10.0;
  lp.forcing_range = 10.0;
  // the pairs in the order found, so row k is the same pair at q ± h q̇ (a rate changing sign
  // between the samples would move it between the approaching and receding groups)
  op.approaching_first = sp.approaching_first = lp.approaching_first = false;
  EeAttractorParams ep;
  ep.point_offset = 0.1;
  struct Maps {  // the components' task maps over one shared kinematics pass
    TickKinematics<7> tick;
    ObstacleRepulsion<7> obstacles;
    SelfRepulsion<7> self;
    LimitRepulsion<7> limits;
    EeAttractor<7> ee;
    Maps(const RobotModel<7>& m, const World& w, const ObstacleRepulsionParams& o, const SelfRepulsionParams& s,
         const LimitRepulsionParams& l, const EeAttractorParams& e)
        : tick(m), obstacles(m, o), self(m, s), limits(m, l), ee(m, e) {
      tick.set_world(&w);
    }
    void update(const Vec<7>& q, const Vec<7>& qd) {
      tick.update(q, qd);
      obstacles.update(tick);
      self.update(tick);
      limits.update(tick);
      ee.update(tick);
    }
  };
  Rng rng(404);
  for (int t = 0; t < 5; ++t) {
    const Vec<7> q = panda.q_neutral + random_mat<7, 1>(rng, -0.3, 0.3), qd = random_mat<7, 1>(rng);
    Maps c(panda, w, op, sp, lp, ep), cp(panda, w, op, sp, lp, ep), cm(panda, w, op, sp, lp, ep);
    c.update(q, qd);
    const double h = kFdStep;
    cp.update(q + h * qd, qd);
    cm.update(q - h * qd, qd);
    auto check_batch = [&](const PairBatch<7>& b, const PairBatch<7>& bp, const PairBatch<7>& bm) {
      REQUIRE(b.size() == bp.size());
      REQUIRE(b.size() == bm.size());
      REQUIRE(b.size() > 0);
      int ok = 0;
      for (int k = 0; k < b.size(); ++k) {
        const double v_fd = (bp.x(k) - bm.x(k)) / (2 * h);
        const double a_fd = (bp.row(k).dot(qd) - bm.row(k).dot(qd)) / (2 * h);
        // a box's closest feature can switch between samples; count agreements
        if (std::abs(v_fd - b.xd(k)) < 1e-6 * (1 + std::abs(v_fd)) && std::abs(b.row(k).dot(qd) - b.xd(k)) < 1e-12 * (1 + std::abs(v_fd)) &&
            std::abs(a_fd - b.jdot_qdot(k)) < 1e-5 * (1 + std::abs(a_fd)))
          ++ok;
      }
      CHECK(ok >= b.size() * 95 / 100);
    };
    check_batch(c.obstacles.pairs(), cp.obstacles.pairs(), cm.obstacles.pairs());
    check_batch(c.self.pairs(), cp.self.pairs(), cm.self.pairs());
    check_batch(c.limits.pairs(), cp.limits.pairs(), cm.limits.pairs());
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d v_fd = (cp.ee.points()[k].state.x - cm.ee.points()[k].state.x) / (2 * h);
      const Eigen::Vector3d a_fd = (cp.ee.points()[k].state.J - cm.ee.points()[k].state.J) * qd / (2 * h);
      CHECK(rel_err(v_fd, c.ee.points()[k].state.xd) < 1e-7);
      CHECK(rel_err(a_fd, c.ee.points()[k].state.Jdot_qdot) < 1e-7);
    }
  }
}
