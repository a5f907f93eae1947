// Python bindings: problem sets, the evaluation, and trained policies (the example trainer's exports)
// stepped in the trainer's environment.
#include "bindings.hpp"

#include <fabrics/sim/evaluation.hpp>
#include <fabrics/sim/problem_set.hpp>

#include "../../examples/trainer/config.hpp"

#include <memory>

namespace fabrics::python {
namespace {

/// \p h as a float32 vector of \p n values (checked like vector()).
Eigen::VectorXf float_vector(py::handle h, Eigen::Index n, const std::string& what) {
  const Eigen::VectorXd v = vector<Eigen::Dynamic>(h, what);
  if (v.size() != n) throw py::value_error(what + ": expected shape (" + std::to_string(n) + ",), got (" + std::to_string(v.size()) + ",)");
  return v.cast<float>();
}

/// A float32 NumPy copy of \p v.
py::array_t<float> to_numpy_f(const Eigen::VectorXf& v) {
  py::array_t<float> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

/// A policy exported by the example trainer (FILE.safetensors with FILE.safetensors.json beside it)
/// for a robot model: the actor network, its description, and the robot it was trained for.
template <int N>
struct TrainedPolicy {
  TrainedPolicy(const RobotModel<N>& m, const std::string& p) : model(std::make_shared<const RobotModel<N>>(m)), path(p) {
    info = trainer::load_policy_info(path + ".json");
    if (info.robot != model->name) throw Error("policy '" + path + "' was trained for " + info.robot + ", not " + model->name);
    trainer::FabricEnv<N> env(model, info.env);
    policy = trainer::load_policy(info, path, env.obs_dim(), env.act_dim());
  }
  /// The environment the policy was trained in (dynamics: simulator in the loop; None: as trained).
  std::unique_ptr<trainer::FabricEnv<N>> make_env(const py::object& dynamics) const {
    trainer::EnvConfig c = info.env;
    if (!dynamics.is_none()) c.dynamics = dynamics.cast<bool>();
    return std::make_unique<trainer::FabricEnv<N>>(model, c);
  }
  std::shared_ptr<const RobotModel<N>> model;
  std::string path;
  trainer::PolicyInfo info;
  std::unique_ptr<ppo::Policy> policy;
};

template <int N>
void bind_dof(py::module_& m) {
  using Model = RobotModel<N>;
  m.def(
      "evaluate_problem",
      [](const Model& r, const Problem& p, const FabricParams& params, py::object options) {
        EvalOptions o;
        if (options.is_none())
          o.keypoints = KeypointBox::for_robot(r.name);
        else
          o = options.cast<EvalOptions>();
        py::gil_scoped_release nogil;
        return evaluate_problem(r, params, p, o);
      },
      py::arg("model"), py::arg("problem"), py::arg("params") = FabricParams{}, py::arg("options") = py::none(),
      "Rolls problem out with a FabricController of params (simulator in the loop unless options.dynamics is False) and "
      "returns its ProblemResult. options None: EvalOptions() with the robot's keypoint box. Releases the GIL: "
      "problems evaluate in parallel from Python threads.");

  using Env = trainer::FabricEnv<N>;
  using Pol = TrainedPolicy<N>;
  py::class_<Env>(m, dof_name("FabricEnv", N).c_str(),
                  "The example trainer's environment (thesis 3.4): the policy's observation (BPS, exploration map, "
                  "keypoints, fabric state), its actions (goal offsets, joint target, the fabrics switch) and the fabric "
                  "steps between them. Make one with Policy.make_env().")
      .def(
          "reset_to", [](Env& e, const Problem& p) { return to_numpy_f(e.reset_to(p)); }, py::arg("problem"),
          "Starts an episode on problem; returns the first observation (float32, shape (obs_dim,)).")
      .def(
          "step",
          [](Env& e, py::handle a) {
            const Eigen::VectorXf action = float_vector(a, e.act_dim(), "FabricEnv.step: action");
            ppo::StepResult r;
            {
              py::gil_scoped_release nogil;
              r = e.step(action);
            }
            return py::make_tuple(to_numpy_f(r.observation), r.reward, r.terminated, r.truncated);
          },
          py::arg("action"),
          "Applies action (clipped to +-1) for one policy step (ticks_per_action fabric steps); returns (observation, "
          "reward, terminated, truncated).")
      .def("result", &Env::result, "Metrics of the current or last episode (ProblemResult; reaction_time is the caller's).")
      .def_property_readonly("obs_dim", &Env::obs_dim, "Observation width.")
      .def_property_readonly("act_dim", &Env::act_dim, "Action width.")
      .def_property_readonly("max_actions", &Env::max_actions, "Policy steps per episode.")
      .def_property_readonly("ticks_per_action", &Env::ticks_per_action, "Fabric steps per policy step.")
      .def_property_readonly("switch_on", &Env::switch_on, "Whether the fabrics switch is on.")
      .def_property_readonly("fabric_state", [](const Env& e) { return e.fabric_state(); }, "The fabric's state (a copy).");

  py::class_<Pol>(m, dof_name("Policy", N).c_str(),
                  "A policy exported by the example trainer (FILE.safetensors, with FILE.safetensors.json beside it) for "
                  "the robot it was trained for. Acts deterministically (the Gaussian mean).")
      .def(py::init<const Model&, const std::string&>(), py::arg("model"), py::arg("path"),
           "Loads the export at path for model (raises fabrics.Error naming the file, field or tensor at fault, or a "
           "robot other than the one it was trained for).")
      .def(
          "act",
          [](Pol& p, py::handle obs) {
            const Eigen::VectorXf o = float_vector(obs, p.policy->obs_dim(), "Policy.act: observation");
            Eigen::VectorXf a(p.policy->act_dim());
            p.policy->act(o, a);
            return to_numpy_f(a);
          },
          py::arg("observation"), "The deterministic action (float32, shape (act_dim,)) for a raw observation.")
      .def("make_env", &Pol::make_env, py::arg("dynamics") = py::none(),
           "A FabricEnv as the policy was trained in (dynamics: True for the simulator in the loop, False for ideal "
           "tracking, None as trained).")
      .def_property_readonly("obs_dim", [](const Pol& p) { return p.policy->obs_dim(); }, "Observation width.")
      .def_property_readonly("act_dim", [](const Pol& p) { return p.policy->act_dim(); }, "Action width.")
      .def_property_readonly("robot", [](const Pol& p) { return p.info.robot; }, "The robot it was trained for.")
      .def_property_readonly("network", [](const Pol& p) { return p.info.network == trainer::NetworkKind::kCnn ? "cnn" : "mlp"; },
                             "Network family: 'mlp' or 'cnn'.")
      .def_readonly("path", &Pol::path, "The export's path.");
  m.def("Policy", [](const Model& r, const std::string& path) { return std::make_unique<Pol>(r, path); }, py::arg("model"), py::arg("path"),
        "A Policy6 or Policy7: the trainer's export at path, for model.");
  m.def(
      "rollout_policy",
      [](Env& e, Pol& p, const Problem& problem) {
        py::gil_scoped_release nogil;
        return trainer::rollout_policy(e, *p.policy, problem);
      },
      py::arg("env"), py::arg("policy"), py::arg("problem"),
      "Rolls policy out on problem in env in C++ (one deterministic action per policy step until a collision, the "
      "time limit or strict success), as fabrics-eval --policy does; returns the ProblemResult (reaction_time: "
      "median policy inference + BPS update). Releases the GIL.");
  m.def(
      "evaluate_policy",
      [](const Pol& p, const std::vector<Problem>& problems, int limit, int jobs, py::object dynamics) {
        trainer::PolicyInfo info = p.info;
        if (!dynamics.is_none()) info.env.dynamics = dynamics.cast<bool>();
        py::gil_scoped_release nogil;
        return trainer::evaluate_policy<N>(p.model, info, p.path, problems, limit, jobs);
      },
      py::arg("policy"), py::arg("problems"), py::arg("limit") = -1, py::arg("jobs") = 1, py::arg("dynamics") = py::none(),
      "The policy on the first limit problems (all if negative) over jobs threads, in problem order (results do not "
      "depend on jobs). Releases the GIL.");
}

}  // namespace

void bind_eval(py::module_& m) {
  py::class_<ProblemGoal>(m, "ProblemGoal", "A problem's goal: a pose of a named frame, and optionally a configuration reaching it.")
      .def(py::init([](py::handle X, const std::string& frame, py::handle q) {
             ProblemGoal g;
             g.X_BG = pose(X, "ProblemGoal: pose");
             g.frame = frame;
             if (!q.is_none()) {
               const Eigen::VectorXd v = vector<Eigen::Dynamic>(q, "ProblemGoal: configuration");
               g.configuration.assign(v.data(), v.data() + v.size());
             }
             return g;
           }),
           py::arg("pose"), py::arg("frame"), py::arg("configuration") = py::none())
      .def_readwrite("frame", &ProblemGoal::frame, "Frame the pose is for (e.g. 'panda_hand').")
      .def_property("pose", [](const ProblemGoal& g) { return to_numpy(g.X_BG); },
                    [](ProblemGoal& g, py::handle X) { g.X_BG = pose(X, "ProblemGoal.pose"); }, "Goal pose (4x4, base frame).")
      .def_property(
          "configuration", [](const ProblemGoal& g) { return to_numpy(Eigen::Map<const Eigen::VectorXd>(g.configuration.data(), g.configuration.size())); },
          [](ProblemGoal& g, py::handle q) {
            const Eigen::VectorXd v = vector<Eigen::Dynamic>(q, "ProblemGoal.configuration");
            g.configuration.assign(v.data(), v.data() + v.size());
          },
          "Joint values that reach the goal (may be empty).");

  py::class_<AllowedContact>(m, "AllowedContact", "Robot links that may touch one obstacle of a problem (not collisions).")
      .def(py::init([](int obstacle, const std::vector<std::string>& links, bool all_links) {
             return AllowedContact{obstacle, all_links, links};
           }),
           py::arg("obstacle"), py::arg("links") = std::vector<std::string>{}, py::arg("all_links") = false,
           "Links (or frames) that may touch obstacle (its index in the problem's world); all_links for every link.")
      .def_readwrite("obstacle", &AllowedContact::obstacle, "Index of the obstacle in the problem's world.")
      .def_readwrite("all_links", &AllowedContact::all_links, "Every link may touch it.")
      .def_readwrite("links", &AllowedContact::links, "Names of the links (or of their frames) that may touch it.");
  py::class_<Problem>(m, "Problem", "One motion problem: obstacles, start configuration, goal.")
      .def(py::init([](const std::string& name, const World& w, py::handle start, const ProblemGoal& goal) {
             Problem p;
             p.name = name;
             p.world = w;
             const Eigen::VectorXd v = vector<Eigen::Dynamic>(start, "Problem: start");
             p.start.assign(v.data(), v.data() + v.size());
             p.goal = goal;
             return p;
           }),
           py::arg("name"), py::arg("world"), py::arg("start"), py::arg("goal"), "A problem (the world is copied).")
      .def_readwrite("name", &Problem::name, "Unique name within its set.")
      .def_readwrite("world", &Problem::world, "Obstacles (edited in place).")
      .def_property(
          "start", [](const Problem& p) { return to_numpy(Eigen::Map<const Eigen::VectorXd>(p.start.data(), p.start.size())); },
          [](Problem& p, py::handle q) {
            const Eigen::VectorXd v = vector<Eigen::Dynamic>(q, "Problem.start");
            p.start.assign(v.data(), v.data() + v.size());
          },
          "Start configuration (rad or m).")
      .def_readwrite("goal", &Problem::goal, "The goal (ProblemGoal, edited in place).")
      .def_readwrite("allowed_contacts", &Problem::allowed_contacts,
                     "Contacts that are not collisions (a list of AllowedContact; assign the whole list).");

  py::class_<ProblemSet>(m, "ProblemSet", "A named robot and its problems (DESIGN.md's problem-set format).")
      .def(py::init([](const std::string& robot, const std::vector<Problem>& problems) { return ProblemSet{robot, problems}; }),
           py::arg("robot"), py::arg("problems") = std::vector<Problem>{})
      .def_readwrite("robot", &ProblemSet::robot, "Robot name ('panda', 'ur5e', ...).")
      .def_readwrite("problems", &ProblemSet::problems, "The problems (a list copy: assign a new list to change them).")
      .def("__len__", [](const ProblemSet& s) { return s.problems.size(); })
      .def("__getitem__", [](const ProblemSet& s, long i) {
        const long n = static_cast<long>(s.problems.size());
        if (i < 0) i += n;
        if (i < 0 || i >= n) throw py::index_error("ProblemSet: no problem " + std::to_string(i));
        return s.problems[static_cast<std::size_t>(i)];
      }, "A copy of problem i.")
      .def("append", [](ProblemSet& s, const Problem& p) { s.problems.push_back(p); }, py::arg("problem"), "Appends a copy of problem.")
      .def("validate", &ProblemSet::validate<7>, py::arg("model"), "Checks every problem against model (raises fabrics.Error naming it).")
      .def("validate", &ProblemSet::validate<6>, py::arg("model"));
  m.def("load_problem_set", &load_problem_set, py::arg("path"), "Reads a problem-set JSON file (raises fabrics.Error naming the file and field).");
  m.def("save_problem_set", &save_problem_set, py::arg("set"), py::arg("path"), "Writes a problem set as JSON, atomically.");

  py::class_<KeypointBox>(m, "KeypointBox", "The box whose 8 corners are the end-effector keypoints (thesis 3.4.2), in the goal frame.")
      .def(py::init<>())
      .def_static("for_robot", &KeypointBox::for_robot, py::arg("name"), "The bundled robot's box (a 10 cm cube for others).")
      .def_property("center", [](const KeypointBox& k) { return to_numpy(k.center); },
                    [](KeypointBox& k, py::handle v) { k.center = vector<3>(v, "KeypointBox.center"); }, "Box centre in the frame (m).")
      .def_property("half_extents", [](const KeypointBox& k) { return to_numpy(k.half_extents); },
                    [](KeypointBox& k, py::handle v) { k.half_extents = vector<3>(v, "KeypointBox.half_extents"); }, "Half side lengths (m).")
      .def("error", [](const KeypointBox& k, py::handle A, py::handle B) { return k.error(pose(A, "KeypointBox.error: a"), pose(B, "KeypointBox.error: b")); },
           py::arg("a"), py::arg("b"), "Mean distance between the corresponding keypoints of poses a and b (m).");

  py::class_<EvalOptions>(m, "EvalOptions", "How problems are rolled out.")
      .def(py::init<>())
      .def_readwrite("dynamics", &EvalOptions::dynamics, "Simulator in the loop (else ideal tracking).")
      .def_readwrite("time_limit", &EvalOptions::time_limit, "Robot time per problem (s).")
      .def_readwrite("control_rate", &EvalOptions::control_rate, "Fabric rate (Hz).")
      .def_readwrite("keypoint_threshold", &EvalOptions::keypoint_threshold, "Success threshold on the mean keypoint error (m).")
      .def_readwrite("position_tolerance", &EvalOptions::position_tolerance, "Strict success: position error (m).")
      .def_readwrite("angle_tolerance", &EvalOptions::angle_tolerance, "Strict success: orientation error (rad).")
      .def_readwrite("keypoints", &EvalOptions::keypoints, "Keypoint box in the goal frame (KeypointBox).")
      .def_readwrite("without_obstacles", &EvalOptions::without_obstacles, "Drop the obstacles.")
      .def_readwrite("posture", &EvalOptions::posture, "Set the goal with set_goal_with_posture.")
      .def_readwrite("approach_configuration", &EvalOptions::approach_configuration,
                     "Give the goal approach the problem's goal.configuration (every sphere's goal position).")
      .def_property(
          "base_contacts", [](const EvalOptions& o) { return o.contacts.base_contacts; },
          [](EvalOptions& o, bool v) { o.contacts.base_contacts = v; }, "Count contacts of the base's spheres (link -1) as collisions.");

  py::class_<ProblemResult>(m, "ProblemResult", "What one rollout gave (DESIGN.md's metrics).")
      .def_readonly("name", &ProblemResult::name, "Problem name.")
      .def_readonly("success_keypoint", &ProblemResult::success_keypoint, "Keypoint error below the threshold before any collision.")
      .def_readonly("success_strict", &ProblemResult::success_strict, "1 cm / 15 degrees reached before any collision.")
      .def_readonly("collision_world", &ProblemResult::collision_world, "A world contact occurred.")
      .def_readonly("collision_self", &ProblemResult::collision_self, "A self contact occurred.")
      .def_readonly("time_to_goal", &ProblemResult::time_to_goal, "First time of strict success (s; NaN if none).")
      .def_readonly("time_to_keypoint", &ProblemResult::time_to_keypoint, "First time of keypoint success (s; NaN if none).")
      .def_readonly("duration", &ProblemResult::duration, "Robot time rolled out (s).")
      .def_readonly("path_length", &ProblemResult::path_length, "Path length of the goal frame (m).")
      .def_readonly("peak_jerk", &ProblemResult::peak_jerk, "Largest commanded joint jerk (rad/s^3).")
      .def_readonly("reaction_time", &ProblemResult::reaction_time, "Median wall time of one step (s).")
      .def_readonly("final_position_error", &ProblemResult::final_position_error, "At the end (m).")
      .def_readonly("final_angle_error", &ProblemResult::final_angle_error, "At the end (rad).")
      .def_readonly("final_keypoint_error", &ProblemResult::final_keypoint_error, "At the end (m).")
      .def_readonly("goal_clearance", &ProblemResult::goal_clearance, "Clearance of goal.configuration (m; NaN if none).")
      .def("__repr__", [](const ProblemResult& r) {
        return "<fabrics.ProblemResult '" + r.name + "' success_strict=" + (r.success_strict ? "True" : "False") +
               " final_position_error=" + std::to_string(r.final_position_error) + ">";
      });

  py::class_<EvalSummary>(m, "EvalSummary", "Aggregate metrics of a problem set.")
      .def_readonly("problems", &EvalSummary::problems, "Problems rolled out.")
      .def_readonly("success_keypoint", &EvalSummary::success_keypoint, "Fraction successful at the keypoint threshold.")
      .def_readonly("success_strict", &EvalSummary::success_strict, "Fraction successful at 1 cm / 15 degrees.")
      .def_readonly("collision", &EvalSummary::collision, "Fraction with any collision.")
      .def_readonly("collision_world", &EvalSummary::collision_world, "Fraction with a world collision.")
      .def_readonly("collision_self", &EvalSummary::collision_self, "Fraction with a self collision.")
      .def_readonly("reaction_time", &EvalSummary::reaction_time, "Median over problems of the median step time (s).")
      .def_readonly("time_to_goal", &EvalSummary::time_to_goal, "Median time to strict goal over successes (s).")
      .def_readonly("path_length", &EvalSummary::path_length, "Median goal-frame path length over strict successes (m).")
      .def_readonly("peak_jerk", &EvalSummary::peak_jerk, "Median over problems of the peak jerk (rad/s^3).")
      .def_readonly("goal_clearance", &EvalSummary::goal_clearance, "Median goal clearance over problems that give one (m).")
      .def_readonly("final_position_error", &EvalSummary::final_position_error, "Median final position error (m).")
      .def_readonly("final_position_error_p90", &EvalSummary::final_position_error_p90, "Its 90th percentile (m).")
      .def_readonly("final_angle_error", &EvalSummary::final_angle_error, "Median final orientation error (rad).")
      .def_readonly("final_angle_error_p90", &EvalSummary::final_angle_error_p90, "Its 90th percentile (rad).");
  m.def("summarize", &summarize, py::arg("results"), "Aggregates a list of ProblemResult into an EvalSummary.");

  bind_dof<6>(m);
  bind_dof<7>(m);
}

}  // namespace fabrics::python
