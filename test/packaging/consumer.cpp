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
  std::printf("fabrics %s, ppo %s: qdd = (%g, %g)\n", kVersion, ppo::kVersion, qdd[0], qdd[1]);
  return qdd[0] < 0 && qdd.allFinite() ? 0 : 1;
}
