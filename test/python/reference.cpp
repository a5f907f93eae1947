// The C++ side of the Python bindings' agreement tests (test/python): computes, in C++ alone, what
// the tests then compute through the module, and writes it as JSON (nlohmann's number output
// round-trips every double exactly).
//
//   fabrics_py_reference kinematics OUT.json            FK, frame Jacobians, sphere centres (Panda, UR5e)
//   fabrics_py_reference reach STEPS OUT.json           the reach example's scene: q and qd after every step
//   fabrics_py_reference eval PROBLEMS.json OUT.json    evaluate_problem, ideal tracking and simulator
//   fabrics_py_reference policy POLICY PROBLEMS.json OUT.json   trainer::evaluate_policy, ideal tracking
#include <fabrics/fabrics.hpp>
#include <fabrics/io.hpp>
#include <fabrics/sim/evaluation.hpp>

#include "../../examples/reach_scene.hpp"
#include "../../examples/trainer/config.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <vector>

using namespace fabrics;
using nlohmann::json;

namespace {

template <class M>
json matrix_json(const M& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) r.push_back(m(i, j));
    rows.push_back(r);
  }
  return rows;
}

template <int N>
json vector_json(const Vec<N>& v) {
  return std::vector<double>(v.data(), v.data() + N);
}

/// The configurations the test visits: q_neutral and three points of the joint ranges.
template <int N>
std::vector<Vec<N>> configurations(const RobotModel<N>& m) {
  std::vector<Vec<N>> qs{m.q_neutral};
  for (int k = 0; k < 3; ++k) {
    Vec<N> u;
    for (int j = 0; j < N; ++j) u[j] = 0.1 + 0.8 * std::fmod(0.37 * (k + 1) + 0.23 * j, 1.0);
    qs.push_back(m.configuration_at(u));
  }
  return qs;
}

template <int N>
json kinematics_json(const RobotModel<N>& m) {
  json out = json::array();
  KinematicsData<N> kin(m);
  for (const Vec<N>& q : configurations(m)) {
    forward_kinematics(m, kin, q);
    sphere_kinematics(m, kin);
    json frames = json::object();
    for (const char* f : {"tip", "first_link"}) {
      const int i = std::string(f) == "tip" ? m.tip_frame : m.frame_index(m.link_names[0]);
      frames[f] = {{"index", i}, {"pose", matrix_json(frame_pose(m, kin, i).matrix())}, {"jacobian", matrix_json(frame_jacobian(m, kin, i))}};
    }
    out.push_back({{"q", vector_json<N>(q)}, {"frames", frames}, {"sphere_centers", matrix_json(kin.sphere_centers)},
                   {"sphere_jacobian_last", matrix_json(kin.sphere_jacobian(static_cast<int>(m.spheres.size()) - 1))}});
  }
  return out;
}

json result_json(const ProblemResult& r) {
  auto num = [](double v) { return std::isnan(v) ? json(nullptr) : json(v); };
  return {{"name", r.name},
          {"success_keypoint", r.success_keypoint},
          {"success_strict", r.success_strict},
          {"collision_world", r.collision_world},
          {"collision_self", r.collision_self},
          {"time_to_goal", num(r.time_to_goal)},
          {"duration", r.duration},
          {"path_length", r.path_length},
          {"peak_jerk", r.peak_jerk},
          {"final_position_error", r.final_position_error},
          {"final_angle_error", r.final_angle_error},
          {"final_keypoint_error", r.final_keypoint_error}};
}

/// The reach example's scene (examples/reach.cpp): a box between the hand and a goal behind it.
json reach_json(int steps) {
  const RobotModel<7> panda = robots::panda();
  const examples::ReachScene scene;
  FabricController<7> fabric(panda);
  fabric.set_world(scene.world);
  fabric.set_goal(scene.X_goal, scene.goal_frame);
  FabricState<7> s;
  s.q = panda.q_neutral;
  json q = json::array(), qd = json::array();
  for (int k = 0; k < steps; ++k) {
    s = fabric.step(s, 1.0 / 60.0);
    q.push_back(vector_json<7>(s.q));
    qd.push_back(vector_json<7>(s.qd));
  }
  return {{"q", q}, {"qd", qd}, {"min_clearance", fabric.diagnostics().components.min_clearance}};
}

}  // namespace

int main(int argc, char** argv) try {
  const std::string what = argc > 1 ? argv[1] : "";
  json out;
  std::string path;
  if (what == "kinematics" && argc == 3) {
    out = {{"panda", kinematics_json(robots::panda())}, {"ur5e", kinematics_json(robots::ur5e())}};
    path = argv[2];
  } else if (what == "reach" && argc == 4) {
    out = reach_json(std::stoi(argv[2]));
    path = argv[3];
  } else if (what == "eval" && argc == 4) {
    const ProblemSet set = load_problem_set(argv[2]);
    const RobotModel<7> panda = robots::panda();
    for (bool dynamics : {false, true}) {
      EvalOptions o;
      o.dynamics = dynamics;
      o.keypoints = KeypointBox::for_robot(panda.name);
      json rs = json::array();
      for (const Problem& p : set.problems) rs.push_back(result_json(evaluate_problem(panda, FabricParams{}, p, o)));
      out[dynamics ? "dynamics" : "ideal"] = rs;
    }
    path = argv[3];
  } else if (what == "policy" && argc == 5) {
    const ProblemSet set = load_problem_set(argv[3]);
    auto panda = std::make_shared<const RobotModel<7>>(robots::panda());
    trainer::PolicyInfo info = trainer::load_policy_info(std::string(argv[2]) + ".json");
    info.env.dynamics = false;
    json rs = json::array();
    for (const ProblemResult& r : trainer::evaluate_policy<7>(panda, info, argv[2], set.problems, -1, 1)) rs.push_back(result_json(r));
    out["ideal"] = rs;
    path = argv[4];
  } else {
    std::fprintf(stderr, "usage: fabrics_py_reference kinematics OUT | reach STEPS OUT | eval PROBLEMS OUT | policy POLICY PROBLEMS OUT\n");
    return 2;
  }
  write_file_atomic(path, out.dump() + "\n");
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "fabrics_py_reference: %s\n", e.what());
  return 1;
}
