// fabrics-mbm-import: MotionBenchMaker problems (a folder of MoveIt sceneNNNN.yaml +
// requestNNNN.yaml) → a fabrics problem set (DESIGN.md JSON). Goal joint configurations become goal
// poses of --frame by forward kinematics (and are kept as goal.configuration).
//
//   fabrics-mbm-import --scene-dir DIR --out FILE.json [--robot panda] [--no-grasp-targets]
//   fabrics-mbm-import --scene-dir DIR --out FILE.json --urdf ur5.urdf --base offset_link --tip tool0
//                      [--frame NAME] [--name ROBOT] [--no-grasp-targets]
//   … --hold-out K FILE.json: every K-th problem (index K−1, 2K−1, …) goes to FILE.json instead of
//                             --out (a held-out split for training on the rest; K ≥ 2)
//
// Grasp targets. MotionBenchMaker's goals are grasps: the goal configuration closes the gripper
// around an object (e.g. the cage scene's Cube1), collision-free for the real meshes but touching it
// for our collision spheres, which enclose the meshes. The set marks no target, so the importer
// finds it: an obstacle that the spheres of the goal frame's link touch at the goal configuration
// (signed distance below the radius) becomes an allowed contact of that link alone (the problem's
// "allowed_contact"; every other link, and every other obstacle, still counts and is still
// repelled). --no-grasp-targets imports no allowed contacts.
//
// Format (../shared/data/README.md): world.collision_objects[] with primitives and primitive_poses
// (box dimensions are full side lengths, cylinder dimensions [height, radius], sphere [radius]),
// quaternions [x, y, z, w]; an object-level `pose`, where present, is composed with its
// primitive_poses (MoveIt's convention). Start: start_state.joint_state by joint name; goal:
// goal_constraints[0].joint_constraints by joint name.
#include <fabrics/fabrics.hpp>

#include <yaml-cpp/yaml.h>

#include "mbm_yaml.hpp"

#include <cstdio>
#include <cstdlib>
#include <dirent.h>
#include <map>
#include <string>
#include <vector>

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "fabrics-mbm-import: %s\n"
               "usage: fabrics-mbm-import --scene-dir DIR --out FILE.json [--robot %s] [--frame NAME] [--no-grasp-targets]\n"
               "       fabrics-mbm-import --scene-dir DIR --out FILE.json --urdf FILE --base LINK --tip LINK [--frame NAME] [--name ROBOT]\n"
               "                          [--no-grasp-targets]\n"
               "  --hold-out K FILE.json: every K-th problem (index K-1, 2K-1, ...) goes to FILE.json, the rest to --out\n"
               "  (--urdf: any 6- or 7-DOF chain)\n",
               why.c_str(), fabrics::robot_names("|").c_str());
  std::exit(2);
}

/// The obstacles of \p world that the spheres of link \p link touch in the sphere positions of
/// \p kin: the grasp targets of a goal configuration (see the file comment).
template <int N>
std::vector<int> touched_by_link(const fabrics::RobotModel<N>& model, const fabrics::KinematicsData<N>& kin, int link,
                                 const fabrics::World& world) {
  std::vector<int> touched;
  for (int o = 0; o < static_cast<int>(world.size()); ++o)
    for (std::size_t i = 0; i < model.spheres.size(); ++i)
      if (model.spheres[i].link == link &&
          world.obstacles()[static_cast<std::size_t>(o)].signed_distance(kin.sphere_centers.row(static_cast<Eigen::Index>(i)).transpose()) <
              model.spheres[i].radius) {
        touched.push_back(o);
        break;
      }
  return touched;
}

template <int N>
fabrics::ProblemSet import(const fabrics::RobotModel<N>& model, const std::string& robot_name, const std::string& dir,
                           const std::string& frame, bool grasp_targets, int& marked) {
  using namespace fabrics;
  std::vector<std::string> scenes;
  DIR* d = opendir(dir.c_str());
  if (!d) throw Error("cannot open folder '" + dir + "'");
  while (dirent* e = readdir(d)) {
    const std::string n = e->d_name;
    if (n.rfind("scene", 0) == 0 && n.size() > 10 && n.substr(n.size() - 5) == ".yaml") scenes.push_back(n.substr(5, n.size() - 10));
  }
  closedir(d);
  std::sort(scenes.begin(), scenes.end());
  if (scenes.empty()) throw Error("'" + dir + "': no sceneNNNN.yaml files");
  std::string base = dir;
  while (!base.empty() && base.back() == '/') base.pop_back();
  base = base.substr(base.find_last_of('/') + 1);
  const int f = model.frame_index(frame);
  KinematicsData<N> kin(model);
  ProblemSet set;
  set.robot = robot_name;
  for (const std::string& id : scenes) {
    const std::string req_path = dir + "/request" + id + ".yaml";
    Problem p;
    p.name = base + "-" + id;
    p.world = mbm::read_scene(dir + "/scene" + id + ".yaml");
    const mbm::Request req = mbm::read_request(req_path);
    const std::map<std::string, double>&start = req.start, &goal = req.goal;
    Vec<N> q0, q1;
    for (int j = 0; j < N; ++j) {
      const std::string& jn = model.joint_names[j];
      if (!start.count(jn)) throw Error(req_path + ": start_state has no joint '" + jn + "'");
      if (!goal.count(jn)) throw Error(req_path + ": goal_constraints have no joint '" + jn + "'");
      q0[j] = start.at(jn), q1[j] = goal.at(jn);
    }
    forward_kinematics(model, kin, q1);
    p.start.assign(q0.data(), q0.data() + N);
    p.goal.frame = frame;
    p.goal.X_BG = frame_pose(model, kin, f);
    p.goal.configuration.assign(q1.data(), q1.data() + N);
    const int link = model.frames[static_cast<std::size_t>(f)].link;
    if (grasp_targets && link >= 0) {
      sphere_kinematics(model, kin);
      for (int o : touched_by_link(model, kin, link, p.world))
        p.allowed_contacts.push_back({o, false, {model.link_names[static_cast<std::size_t>(link)]}}), ++marked;
    }
    set.problems.push_back(std::move(p));
  }
  return set;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir, out, robot = "panda", urdf, base, tip, frame, name, held_out;
  int hold_every = 0;
  bool grasp_targets = true;
  int marked = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--scene-dir") dir = value();
    else if (k == "--out") out = value();
    else if (k == "--robot") robot = value();
    else if (k == "--urdf") urdf = value();
    else if (k == "--base") base = value();
    else if (k == "--tip") tip = value();
    else if (k == "--frame") frame = value();
    else if (k == "--name") name = value();
    else if (k == "--no-grasp-targets") grasp_targets = false;
    else if (k == "--hold-out") {
      const std::string v = value();
      char* end = nullptr;
      const long kk = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end != '\0' || kk < 2) usage("--hold-out K needs an integer K >= 2, not '" + v + "'");
      hold_every = static_cast<int>(kk);
      held_out = value();
    }
    else usage("unknown option '" + k + "'");
  }
  if (dir.empty() || out.empty()) usage("--scene-dir and --out are required");
  try {
    fabrics::ProblemSet set;
    if (!urdf.empty()) {
      if (base.empty() || tip.empty()) usage("--urdf needs --base and --tip");
      set = fabrics::with_urdf(urdf, base, tip, fabrics::UrdfOptions{},
                               [&](const auto& m) { return import(m, name.empty() ? m.name : name, dir, frame.empty() ? tip : frame, grasp_targets, marked); });
    } else {
      const fabrics::RobotEntry* entry = fabrics::find_robot(robot);
      if (!entry) usage("--robot must be one of " + fabrics::robot_names() + ", or give --urdf FILE --base LINK --tip LINK");
      const std::string goal_frame = frame.empty() ? entry->goal_frame : frame;
      set = fabrics::with_robot(robot, [&](const auto& m) { return import(m, robot, dir, goal_frame, grasp_targets, marked); });
    }
    if (hold_every > 0) {
      if (held_out == out) usage("--hold-out FILE must differ from --out");
      fabrics::ProblemSet test;
      test.robot = set.robot;
      std::vector<fabrics::Problem> train;
      for (std::size_t i = 0; i < set.problems.size(); ++i)
        ((i + 1) % static_cast<std::size_t>(hold_every) == 0 ? test.problems : train).push_back(std::move(set.problems[i]));
      set.problems = std::move(train);
      fabrics::save_problem_set(test, held_out);
      std::printf("fabrics-mbm-import: %zu held-out problems (every %d-th) → %s\n", test.problems.size(), hold_every, held_out.c_str());
    }
    fabrics::save_problem_set(set, out);
    std::printf("fabrics-mbm-import: %zu problems from %s → %s (%d grasp targets marked as allowed contacts of the goal frame's link%s)\n",
                set.problems.size(), dir.c_str(), out.c_str(), marked, grasp_targets ? "" : ": --no-grasp-targets");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fabrics-mbm-import: %s\n", e.what());
    return 1;
  }
}
