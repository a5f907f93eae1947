// The reach example: the Panda goes from its ready pose to a goal behind a box, under the thesis's
// geometric fabric at 60 Hz with ideal tracking. Prints time to goal, final position/orientation
// error, minimum clearance and step-time statistics; writes the trajectory as CSV (atomically).
//
//   reach [trajectory.csv]
#include <fabrics/fabrics.hpp>

#include "reach_scene.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

int main(int argc, char** argv) {
  using namespace fabrics;
  const std::string csv_path = argc > 1 ? argv[1] : "reach_trajectory.csv";
  const RobotModel<7> panda = robots::panda();

  // A 4 cm thick, 30 cm wide, 30 cm tall box stands on the floor between the hand and a goal on
  // its far side: the hand has to go over it and come down behind it (reach_scene.hpp).
  const examples::ReachScene scene;
  const World& world = scene.world;
  const Eigen::Isometry3d& X_goal = scene.X_goal;

  FabricController<7> fabric(panda);
  fabric.set_world(world);
  fabric.set_goal(X_goal, "panda_hand");
  CollisionChecker<7> checker(panda);

  FabricState<7> state;
  state.q = panda.q_neutral;
  const double dt = 1.0 / 60.0;
  std::vector<double> step_us;
  double min_clearance = 1e9, t_goal = -1;
  int collisions = 0;
  std::string rows = "t,q1,q2,q3,q4,q5,q6,q7,x,y,z,clearance\n";
  KinematicsData<7> kin(panda);
  for (int k = 0; k < 20 * 60; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    state = fabric.step(state, dt);
    step_us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    forward_kinematics(panda, kin, state.q);
    sphere_kinematics(panda, kin);
    collisions += checker.check(kin, world).any();
    const double clearance = fabric.diagnostics().components.min_clearance;
    min_clearance = std::min(min_clearance, clearance);
    const Eigen::Isometry3d X = frame_pose(panda, kin, panda.frame_index("panda_hand"));
    char line[256];
    std::snprintf(line, sizeof line, "%.4f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.5f\n", (k + 1) * dt, state.q[0],
                  state.q[1], state.q[2], state.q[3], state.q[4], state.q[5], state.q[6], X.translation().x(),
                  X.translation().y(), X.translation().z(), clearance);
    rows += line;
    const double pos_err = (X.translation() - X_goal.translation()).norm();
    const double rot_err = Eigen::AngleAxisd(X.linear().transpose() * X_goal.linear()).angle();
    if (t_goal < 0 && pos_err < 0.01 && rot_err < 15 * M_PI / 180) t_goal = (k + 1) * dt;
  }
  const Eigen::Isometry3d X = frame_pose(panda, state.q, "panda_hand");
  const double pos_err = (X.translation() - X_goal.translation()).norm();
  const double rot_err = Eigen::AngleAxisd(X.linear().transpose() * X_goal.linear()).angle() * 180 / M_PI;
  std::sort(step_us.begin(), step_us.end());
  std::printf("reach: time to goal (1 cm, 15 deg) %s%.2f s\n", t_goal < 0 ? "not reached, " : "", t_goal < 0 ? 20.0 : t_goal);
  std::printf("reach: final position error %.4f m, orientation error %.2f deg\n", pos_err, rot_err);
  std::printf("reach: minimum clearance %.4f m, colliding states %d\n", min_clearance, collisions);
  std::printf("reach: step time median %.1f us, p99 %.1f us, max %.1f us (%zu steps)\n", step_us[step_us.size() / 2],
              step_us[step_us.size() * 99 / 100], step_us.back(), step_us.size());
  try {
    fabrics::write_file_atomic(csv_path, rows);
  } catch (const fabrics::Error& e) {
    std::fprintf(stderr, "reach: %s\n", e.what());
    return 1;
  }
  std::printf("reach: trajectory written to %s\n", csv_path.c_str());
  return collisions == 0 ? 0 : 2;
}
