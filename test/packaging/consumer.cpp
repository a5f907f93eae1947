// Consumer of the installed package: builds a one-term fabric and checks it pulls toward its target.
#include <fabrics/fabrics.hpp>
#include <ppo/ppo.hpp>

#include <cstdio>

int main() {
  using namespace fabrics;
  const Term<AttractorGeometry<2>, IsotropicEnergy<2>> term(AttractorGeometry<2>(LogCoshPotential<2>(1.0, 2.0)),
                                                           IsotropicEnergy<2>(1.0));
  const LogCoshPotential<2> target(1.0, 2.0);
  const auto fabric = damp(force(energize(pull(IdentityMap<2>{}, term)), target), 1.0);
  Workspace<2> ws;
  const Vec<2> qdd = fabric.evaluate(JointState<2>{Vec<2>(1.0, 0.0), Vec<2>::Zero()}, ws).acceleration();
  // the robot layer: a bundled model, and the URDF loader (links urdfdom) refusing a missing file
  const RobotModel<7> panda = robots::panda();
  const double z = ee_pose(panda, panda.q_neutral).translation().z();
  bool refused = false;
  try {
    (void)load_urdf<7>("/nonexistent.urdf", "a", "b");
  } catch (const Error&) {
    refused = true;
  }
  std::printf("fabrics %s, ppo %s: qdd = (%g, %g), panda hand z = %.3f m\n", kVersion, ppo::kVersion, qdd[0], qdd[1], z);
  return qdd[0] < 0 && qdd.allFinite() && z > 0.5 && refused ? 0 : 1;
}
