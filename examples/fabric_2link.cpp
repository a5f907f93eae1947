// Minimal controller example on the core alone: a planar 2-link arm (links 1 m) reaches a point
// while a circular obstacle sits near the straight path. The end-effector attractor, a joint-space
// posture term and one obstacle barrier are combined, energized once, forced and damped; the
// fabric is integrated at 60 Hz as in thesis eq. 3.13–3.14. Prints the reach time, final error and
// minimum clearance.
#include <fabrics/core/core.hpp>

#include <cmath>
#include <cstdio>

namespace {
using namespace fabrics;

/// Planar forward kinematics: the end-effector point of a 2-link arm.
struct PlanarTip {
  static constexpr int dim = 2;
  template <class Ctx>
  void evaluate(const Ctx& ctx, TaskState<2, 2>& out) const {
    const double a = ctx.q[0], b = ctx.q[0] + ctx.q[1];
    const double da = ctx.qd[0], db = ctx.qd[0] + ctx.qd[1];
    out.x << std::cos(a) + std::cos(b), std::sin(a) + std::sin(b);
    out.J << -std::sin(a) - std::sin(b), -std::sin(b), std::cos(a) + std::cos(b), std::cos(b);
    out.xd = out.J * ctx.qd;
    out.Jdot_qdot << -std::cos(a) * da * da - std::cos(b) * db * db, -std::sin(a) * da * da - std::sin(b) * db * db;
  }
};

/// Clearance of the tip to a circular obstacle (centre c, radius r): x = ‖p − c‖ − r.
struct TipClearance {
  static constexpr int dim = 1;
  Vec<2> centre;
  double radius;
  template <class Ctx>
  void evaluate(const Ctx& ctx, TaskState<1, 2>& out) const {
    TaskState<2, 2> tip;
    PlanarTip{}.evaluate(ctx, tip);
    const Vec<2> e = tip.x - centre;
    const double d = e.norm();
    const Vec<2> n = e / d;
    out.x[0] = d - radius;
    out.J = n.transpose() * tip.J;
    out.xd = out.J * ctx.qd;
    // d̈ = nᵀp̈ + (‖ṗ‖² − (nᵀṗ)²)/d
    out.Jdot_qdot[0] = n.dot(tip.Jdot_qdot) + (tip.xd.squaredNorm() - std::pow(n.dot(tip.xd), 2)) / d;
  }
};
}  // namespace

int main() {
  const Vec<2> goal(-0.6, 1.2);
  const Term<AttractorGeometry<2>, TanhMassEnergy<2>> reach(AttractorGeometry<2>(LogCoshPotential<2>(1.0, 10.0, goal)),
                                                           TanhMassEnergy<2>(TanhMassParams{1.0, 5.0, 10.0, 0.1, 1e-3}, goal));
  const Term<AttractorGeometry<2>, IsotropicEnergy<2>> posture(
      AttractorGeometry<2>(LogCoshPotential<2>(0.5, 1.0, Vec<2>(1.0, 1.0))), IsotropicEnergy<2>(1.0));
  const TipClearance clearance{Vec<2>(0.55, 1.1), 0.2};
  const Term<BarrierGeometry, BarrierEnergy> avoid(BarrierGeometry(BarrierPotential(BarrierParams{0.05, 20.0, 20.0, 0.25, 1e-3})),
                                                   BarrierEnergy(1.0));
  const LogCoshPotential<2> pull_to_goal(4.0, 4.0, goal);
  const BarrierPotential keep_clear(BarrierParams{0.01, 0.0, 20.0, 0.0, 1e-3});
  const PlanarTip tip;
  const auto fabric = damp(force(energize(pull(tip, reach) + pull(IdentityMap<2>{}, posture) + pull(clearance, avoid)),
                                 pull(tip, pull_to_goal) + pull(clearance, keep_clear)),
                           8.0);

  Vec<2> q(0.3, 0.4), qd = Vec<2>::Zero();
  Workspace<2> ws;
  const double dt = 1.0 / 60.0;
  double min_clearance = 1e9, t_reach = -1;
  for (int k = 0; k < 60 * 20; ++k) {
    const Vec<2> qdd = fabric.evaluate(JointState<2>{q, qd}, ws).acceleration();
    q += dt * qd + 0.5 * dt * dt * qdd;
    qd += dt * qdd;
    TaskState<2, 2> p;
    tip.evaluate(JointState<2>{q, qd}, p);
    TaskState<1, 2> c;
    clearance.evaluate(JointState<2>{q, qd}, c);
    min_clearance = std::min(min_clearance, c.x[0]);
    if (t_reach < 0 && (p.x - goal).norm() < 0.01) t_reach = (k + 1) * dt;
  }
  TaskState<2, 2> p;
  tip.evaluate(JointState<2>{q, qd}, p);
  std::printf("2-link fabric: reached 1 cm at t = %.2f s, final error %.2e m, min clearance %.3f m\n", t_reach,
              (p.x - goal).norm(), min_clearance);
  return (p.x - goal).norm() < 0.01 && min_clearance > 0 ? 0 : 1;
}
