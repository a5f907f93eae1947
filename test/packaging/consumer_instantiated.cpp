// Consumer of the installed fabrics::instantiations: steps a FabricController<7> on the bundled
// Panda toward a goal 15 cm from its ready pose and checks the hand got there.
#include <fabrics/fabrics.hpp>

#include <cstdio>

#ifndef FABRICS_EXTERN_TEMPLATES
#error "fabrics::instantiations must define FABRICS_EXTERN_TEMPLATES for its users"
#endif

int main() {
  using namespace fabrics;
  const RobotModel<7> panda = robots::panda();
  FabricController<7> fabric(panda);
  Eigen::Isometry3d goal = ee_pose(panda, panda.q_neutral);
  goal.translation() += Eigen::Vector3d(0.0, 0.15, -0.05);
  fabric.set_goal(goal);
  FabricState<7> s;
  s.q = panda.q_neutral;
  for (int k = 0; k < 5 * 60; ++k) s = fabric.step(s, 1.0 / 60.0);
  const double error = (ee_pose(panda, s.q).translation() - goal.translation()).norm();
  std::printf("FabricController<7> from fabrics::instantiations: hand %.4f m from the goal after 5 s\n", error);
  return error < 0.01 ? 0 : 1;
}
