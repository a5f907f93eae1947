// A user's own fabric term added to the default controller in a few lines: the Panda reaches for
// a goal 5 cm below a virtual table top at z = 0.25 m; with PlaneBarrier in the composition no
// sphere of the arm crosses the plane, and the hand stops just above it.
//
//   custom_term
#include "plane_barrier.hpp"

#include <fabrics/fabrics.hpp>

#include <cstdio>

int main() {
  using namespace fabrics;
  const RobotModel<7> panda = robots::panda();

  example::PlaneBarrier<7>::Params table;  // the plane z = 0.25 m, spheres of link 1 onwards above it
  table.offset = 0.25;
  FabricController<7, example::PlaneBarrier<7>> fabric(panda, FabricParams{}, table);

  Eigen::Isometry3d X_goal = Eigen::Isometry3d::Identity();
  X_goal.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_goal.translation() = Eigen::Vector3d(0.5, 0.1, 0.2);
  fabric.set_goal(X_goal, "panda_hand");

  FabricState<7> state{panda.q_neutral};
  double lowest = 1e9;
  for (int tick = 0; tick < 10 * 60; ++tick) {
    state = fabric.step(state, 1.0 / 60.0);
    lowest = std::min(lowest, fabric.component<example::PlaneBarrier<7>>().min_clearance());
  }
  const Eigen::Vector3d p = frame_pose(panda, state.q, "panda_hand").translation();
  std::printf("hand at (%.3f, %.3f, %.3f) m, goal z %.3f m; closest sphere to the plane: %.4f m\n", p.x(), p.y(), p.z(),
              X_goal.translation().z(), lowest);
  return lowest > 0 ? 0 : 1;
}
