// fabrics-eval: runs the fabric controller over a problem set with the simulator in the loop
// (--sim dynamics, default) or ideal tracking (--sim ideal) and reports DESIGN.md's metrics as a
// table and JSON. Deterministic: results do not depend on --jobs.
//
//   fabrics-eval --problems FILE.json [--robot panda|ur5e] [--urdf FILE --base LINK --tip LINK]
//                [--sim dynamics|ideal] [--jobs N] [--time-limit S] [--records FILE.jsonl]
//                [--json FILE] [--limit N] [--quiet] [--row LABEL] [--without-obstacles]
//                [--posture] [--posture-gain G] [--no-goal-approach] [--no-approach-configuration] [--count-base-contacts]
//                [--policy FILE.safetensors] [--record DIR [--three FILE]]
//                [--planner aitstar|rrtconnect [--planning-time S] [--follow scaling|fabric] [--plan-seed K] [--plan-to-pose]]
// With --record DIR, every rollout's motion is recorded and DIR receives viewer.html (the rollout
// viewer, three.js inlined: opens offline), rollouts.json (its data), summary.svg (success and
// collision rates) and step_times.svg (histogram of the control steps' wall times).
// With --policy, a policy exported by the example trainer (and its FILE.safetensors.json) steers the
// fabric; reaction time is then one policy inference plus the BPS update (median per step).
// With --planner (built where OMPL is found), each problem is planned first (fabrics/plan) and the
// path executed time-scaled (--follow scaling, default) or by the fabric following it (--follow
// fabric); reaction time is then the planning time, the time to the first action.
#include <fabrics/fabrics.hpp>
#include <fabrics/sim/evaluation.hpp>

#include "../examples/trainer/config.hpp"
#ifdef FABRICS_HAVE_OMPL
#include <fabrics/plan/plan_evaluation.hpp>
#endif

#include <nlohmann/json.hpp>
#include "plots.hpp"
#include "viewer.hpp"

#include <sys/stat.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Args {
  std::string problems, robot, urdf, base, tip, records, json, row, policy, record_dir, three, sim = "dynamics", planner, follow = "scaling";
  int jobs = 1, limit = -1;
  double time_limit = 20.0, planning_time = 1.0, posture_gain = 0;
  unsigned long plan_seed = 1;
  bool plan_to_pose = false;
  bool quiet = false, without_obstacles = false, posture = false, approach_configuration = true, base_contacts = false, goal_approach = true, posture_gain_set = false;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "fabrics-eval: %s\n"
               "usage: fabrics-eval --problems FILE.json [--robot NAME] [--urdf FILE --base LINK --tip LINK]\n"
               "                    [--sim dynamics|ideal] [--jobs N] [--time-limit S] [--records FILE.jsonl]\n"
               "                    [--json FILE] [--limit N] [--quiet] [--row LABEL] [--without-obstacles] [--posture]\n"
               "                    [--posture-gain G] [--no-goal-approach] [--no-approach-configuration] [--count-base-contacts]\n"
               "                    [--policy FILE.safetensors] [--record DIR [--three FILE]]\n"
               "                    [--planner aitstar|rrtconnect [--planning-time S] [--follow scaling|fabric] [--plan-seed K] [--plan-to-pose]]\n"
               "  --planner: plan each problem with OMPL's AIT* or RRT-Connect (S s each, default 1), then execute the path\n"
               "             time-scaled within the limits (--follow scaling) or with the fabric following it (--follow fabric)\n"
               "  --plan-to-pose: the plan may end at any collision-free IK solution of the goal pose, not only at goal.configuration\n"
               "  --posture-gain G: the posture's joint-space pull (N m, PostureParams::forcing_gain; --posture and --follow fabric use it)\n"
               "  --no-goal-approach: every pair keeps the full barrier and the guard's margin near the goal (GoalApproachParams off)\n"
               "  --no-approach-configuration: the goal approach relieves only the goal frame's link (not the set's goal.configuration)\n"
               "  --count-base-contacts: contacts of the base's spheres (link -1, which no joint moves) count as collisions\n"
               "  --record DIR: writes DIR/viewer.html (replay, opens offline), rollouts.json, summary.svg, step_times.svg\n"
               "  --policy: a trainer policy export (with FILE.safetensors.json beside it) steers the fabric\n"
               "  --without-obstacles: the same starts and goals with every obstacle removed\n"
               "  --posture: the fabric also pulls toward an IK solution of the goal (set_goal_with_posture)\n"
               "  --row LABEL: print one markdown table row (label, problems, successes, collisions, times) instead of the table\n"
               "  --robot NAME: a bundled robot (%s; default: the set's robot); --urdf: any 6- or 7-DOF chain\n",
               why.c_str(), fabrics::robot_names("|").c_str());
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--problems") a.problems = value();
    else if (k == "--robot") a.robot = value();
    else if (k == "--urdf") a.urdf = value();
    else if (k == "--base") a.base = value();
    else if (k == "--tip") a.tip = value();
    else if (k == "--sim") a.sim = value();
    else if (k == "--jobs") a.jobs = std::atoi(value().c_str());
    else if (k == "--limit") a.limit = std::atoi(value().c_str());
    else if (k == "--time-limit") a.time_limit = std::atof(value().c_str());
    else if (k == "--records") a.records = value();
    else if (k == "--json") a.json = value();
    else if (k == "--quiet") a.quiet = true;
    else if (k == "--row") a.row = value();
    else if (k == "--without-obstacles") a.without_obstacles = true;
    else if (k == "--posture") a.posture = true;
    else if (k == "--no-approach-configuration") a.approach_configuration = false;
    else if (k == "--no-goal-approach") a.goal_approach = false;
    else if (k == "--count-base-contacts") a.base_contacts = true;
    else if (k == "--policy") a.policy = value();
    else if (k == "--record") a.record_dir = value();
    else if (k == "--three") a.three = value();
    else if (k == "--planner") a.planner = value();
    else if (k == "--planning-time") a.planning_time = std::atof(value().c_str());
    else if (k == "--posture-gain") a.posture_gain = std::atof(value().c_str()), a.posture_gain_set = true;
    else if (k == "--follow") a.follow = value();
    else if (k == "--plan-seed") a.plan_seed = std::strtoul(value().c_str(), nullptr, 10);
    else if (k == "--plan-to-pose") a.plan_to_pose = true;
    else if (k == "--help" || k == "-h") usage("help");
    else usage("unknown option '" + k + "'");
  }
  if (a.problems.empty()) usage("--problems is required");
  if (a.sim != "dynamics" && a.sim != "ideal") usage("--sim must be dynamics or ideal");
  if (a.jobs < 1) usage("--jobs must be at least 1");
  if (!(a.time_limit > 0)) usage("--time-limit must be positive");
  if (a.posture_gain_set && !(a.posture_gain >= 0 && std::isfinite(a.posture_gain))) usage("--posture-gain must be a finite gain >= 0");
  if (!a.planner.empty()) {
#ifndef FABRICS_HAVE_OMPL
    usage("--planner: not built (fabrics-eval was configured without OMPL; install libompl-dev, e.g. tools/install_deps.sh, and reconfigure)");
#endif
    if (a.planner != "aitstar" && a.planner != "rrtconnect") usage("--planner must be aitstar or rrtconnect");
    if (a.follow != "scaling" && a.follow != "fabric") usage("--follow must be scaling or fabric");
    if (!(a.planning_time > 0)) usage("--planning-time must be positive");
    if (!a.policy.empty()) usage("--planner and --policy exclude each other");
  }
  if (a.plan_to_pose && a.planner.empty()) usage("--plan-to-pose needs --planner");
  return a;
}

std::string num(double x, int prec = 4) {
  if (!std::isfinite(x)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec + 2, x);
  return b;
}

template <int N>
int run(const fabrics::RobotModel<N>& model, const fabrics::ProblemSet& set, const Args& a) {
  using namespace fabrics;
  set.validate(model);
  EvalOptions opt;
  opt.dynamics = a.sim == "dynamics";
  opt.time_limit = a.time_limit;
  opt.without_obstacles = a.without_obstacles;
  opt.posture = a.posture;
  opt.approach_configuration = a.approach_configuration;
  opt.contacts.base_contacts = a.base_contacts;
  FabricParams params;
  params.obstacle.approach.enabled = a.goal_approach;
  if (a.posture_gain_set) params.posture.forcing_gain = a.posture_gain;
  opt.keypoints = KeypointBox::for_robot(model.name);
  const int n = a.limit >= 0 ? std::min<int>(a.limit, static_cast<int>(set.problems.size())) : static_cast<int>(set.problems.size());
  std::vector<ProblemResult> results(n);
  std::vector<std::string> errors(n);
  const bool recording = !a.record_dir.empty();
  std::vector<Recording> recs(recording ? n : 0);
  std::string three;
  if (recording) {
    three = viewer::load_three(a.three);  // fail before the rollouts, not after
    ::mkdir(a.record_dir.c_str(), 0755);
    struct stat st;
    if (::stat(a.record_dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw Error("--record: cannot create directory '" + a.record_dir + "'");
  }
  if (!a.policy.empty()) {
    trainer::PolicyInfo info = trainer::load_policy_info(a.policy + ".json");
    if (info.robot != model.name) throw Error("policy '" + a.policy + "' was trained for " + info.robot + ", not " + model.name);
    info.env.dynamics = opt.dynamics;
    std::vector<Problem> problems = set.problems;
    if (a.without_obstacles)
      for (Problem& p : problems) p.world = World();
    results = trainer::evaluate_policy<N>(std::make_shared<const RobotModel<N>>(model), info, a.policy, problems, n, a.jobs,
                                          recording ? &recs : nullptr);
  } else {
  std::atomic<int> next{0}, done{0};
  std::mutex print;
  auto worker = [&] {
    for (int i; (i = next++) < n;) {
      try {
        if (a.planner.empty()) {
          results[i] = evaluate_problem(model, params, set.problems[i], opt, recording ? &recs[i] : nullptr);
        } else {
#ifdef FABRICS_HAVE_OMPL
          PlannerOptions popt;
          popt.planner = planner_kind(a.planner);
          popt.time = a.planning_time;
          popt.contacts = opt.contacts;
          popt.seed = a.plan_seed;
          popt.plan_to_pose = a.plan_to_pose;
          results[i] = evaluate_planned(model, params, set.problems[i], opt, popt,
                                        a.follow == "fabric" ? PlanExecution::kFabric : PlanExecution::kTimeScaling, 0.3,
                                        recording ? &recs[i] : nullptr).result;
#endif
        }
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
      const int d = ++done;
      if (!a.quiet) {
        std::lock_guard<std::mutex> lock(print);
        const int w = 40, f = w * d / n;
        std::fprintf(stderr, "\r[%s%s] %d/%d", std::string(f, '#').c_str(), std::string(w - f, '.').c_str(), d, n);
        if (d == n) std::fprintf(stderr, "\n");
      }
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < a.jobs; ++j) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (int i = 0; i < n; ++i)
    if (!errors[i].empty()) throw Error("problem " + std::to_string(i) + " ('" + set.problems[i].name + "'): " + errors[i]);
  }

  const EvalSummary s = summarize(results);
  auto opt_num = [](double x, const char* fmt) {
    if (!std::isfinite(x)) return std::string("—");
    char b[64];
    std::snprintf(b, sizeof b, fmt, x);
    return std::string(b);
  };
  auto reaction = [](double t) {  // µs for a control step, s for a planner's planning time
    char b[64];
    if (t < 0.01)
      std::snprintf(b, sizeof b, "%.0f µs", 1e6 * t);
    else
      std::snprintf(b, sizeof b, "%.2f s", t);
    return std::string(b);
  };
  if (!a.row.empty()) {
    std::printf("| %s | %d | %.0f %% | %.0f %% | %.0f %% (%.0f / %.0f) | %s / %s | %s / %s | %s | %s | %s | %s |\n", a.row.c_str(),
                s.problems, 100 * s.success_keypoint, 100 * s.success_strict, 100 * s.collision, 100 * s.collision_world,
                100 * s.collision_self, opt_num(100 * s.final_position_error, "%.1f").c_str(),
                opt_num(100 * s.final_position_error_p90, "%.1f cm").c_str(), opt_num(s.final_angle_error * 180 / M_PI, "%.1f").c_str(),
                opt_num(s.final_angle_error_p90 * 180 / M_PI, "%.1f°").c_str(), reaction(s.reaction_time).c_str(),
                opt_num(s.time_to_goal, "%.1f s").c_str(), opt_num(s.path_length, "%.2f m").c_str(),
                opt_num(s.peak_jerk, "%.0f rad/s³").c_str());
  } else {
  std::printf("problem set   %s (%s, %d problems, --sim %s%s%s)\n", a.problems.c_str(), model.name.c_str(), s.problems, a.sim.c_str(),
              a.policy.empty() ? "" : ", policy ", a.policy.c_str());
  std::printf("| metric | value |\n|---|---|\n");
  std::printf("| success (keypoint error < %.2f m) | %.1f %% |\n", opt.keypoint_threshold, 100 * s.success_keypoint);
  std::printf("| success (1 cm / 15 deg) | %.1f %% |\n", 100 * s.success_strict);
  std::printf("| collision (world / self) | %.1f %% (%.1f / %.1f) |\n", 100 * s.collision, 100 * s.collision_world, 100 * s.collision_self);
  std::printf("| reaction time (median %s) | %s |\n",
              !a.planner.empty() ? "planning time" : a.policy.empty() ? "fabric step" : "policy inference + BPS update",
              reaction(s.reaction_time).c_str());
  std::printf("| time to goal (median, successes) | %s s |\n", num(s.time_to_goal, 3).c_str());
  std::printf("| path length (median, successes) | %s m |\n", num(s.path_length, 3).c_str());
  std::printf("| peak joint jerk (median) | %s rad/s^3 |\n", num(s.peak_jerk, 3).c_str());
  std::printf("| goal clearance of goal.configuration (median) | %s m |\n", num(s.goal_clearance, 3).c_str());
  std::printf("| final position error (median / p90) | %s / %s m |\n", num(s.final_position_error, 3).c_str(),
              num(s.final_position_error_p90, 3).c_str());
  std::printf("| final orientation error (median / p90) | %s / %s rad |\n", num(s.final_angle_error, 3).c_str(),
              num(s.final_angle_error_p90, 3).c_str());
  }

  auto record = [&](const ProblemResult& r) {
    return "{\"name\":" + nlohmann::json(r.name).dump() + ",\"success_keypoint\":" + (r.success_keypoint ? "true" : "false") +
           ",\"success_strict\":" + (r.success_strict ? "true" : "false") + ",\"collision_world\":" + (r.collision_world ? "true" : "false") +
           ",\"collision_self\":" + (r.collision_self ? "true" : "false") + ",\"time_to_goal\":" + num(r.time_to_goal) +
           ",\"time_to_keypoint\":" + num(r.time_to_keypoint) + ",\"duration\":" + num(r.duration) + ",\"path_length\":" + num(r.path_length) +
           ",\"peak_jerk\":" + num(r.peak_jerk) + ",\"reaction_time\":" + num(r.reaction_time) +
           ",\"final_position_error\":" + num(r.final_position_error) + ",\"final_angle_error\":" + num(r.final_angle_error) +
           ",\"final_keypoint_error\":" + num(r.final_keypoint_error) +
           ",\"goal_clearance\":" + num(r.goal_clearance) + "}";
  };
  if (recording) {
    const std::string title = a.problems + " — " + (a.policy.empty() ? "pure fabrics" : "policy " + a.policy) + ", --sim " + a.sim;
    std::string data = "{\"title\":" + nlohmann::json(title).dump() + ",\"robot\":" + robot_geometry_json(model) + ",\"rollouts\":[";
    std::vector<double> step_us;
    for (int i = 0; i < n; ++i) {
      const Problem& p = set.problems[i];
      data += (i ? ",\n" : "\n") + recording_json(p, a.without_obstacles ? World() : p.world, record(results[i]), recs[i]);
      for (double t : recs[i].step_times) step_us.push_back(1e6 * t);
    }
    data += "]}\n";
    const std::string& d = a.record_dir;
    fabrics::write_file_atomic(d + "/rollouts.json", data);
    fabrics::write_file_atomic(d + "/viewer.html", viewer::html(three, data));
    fabrics::write_file_atomic(
        d + "/summary.svg",
        plots::bar_chart({title, "", "share of " + std::to_string(s.problems) + " problems", true}, {"success (keypoint)", "success (strict)", "collision"},
                         {{"rate", "#1f5fbf"}}, {{s.success_keypoint, s.success_strict, s.collision}}));
    fabrics::write_file_atomic(d + "/step_times.svg",
                               plots::histogram({std::string(a.policy.empty() ? "fabric step" : "policy step (inference + BPS)") +
                                                     " wall time, all recorded steps",
                                                 "µs", "steps", false},
                                                step_us));
    if (!a.quiet) std::fprintf(stderr, "fabrics-eval: recorded %d rollouts: %s/viewer.html\n", n, d.c_str());
  }
  if (!a.records.empty()) {
    std::string text;
    for (const ProblemResult& r : results) text += record(r) + "\n";
    fabrics::write_file_atomic(a.records, text);
  }
  if (!a.json.empty()) {
    std::string text = "{\"problems_file\":" + nlohmann::json(a.problems).dump() + ",\"robot\":" + nlohmann::json(model.name).dump() +
                       ",\"sim\":\"" + a.sim + "\",\"problems\":" + std::to_string(s.problems) +
                       ",\"success_keypoint\":" + num(s.success_keypoint) + ",\"success_strict\":" + num(s.success_strict) +
                       ",\"collision\":" + num(s.collision) + ",\"collision_world\":" + num(s.collision_world) +
                       ",\"collision_self\":" + num(s.collision_self) + ",\"reaction_time\":" + num(s.reaction_time) +
                       ",\"time_to_goal\":" + num(s.time_to_goal) + ",\"path_length\":" + num(s.path_length) +
                       ",\"peak_jerk\":" + num(s.peak_jerk) +
                       ",\"goal_clearance\":" + num(s.goal_clearance) + ",\"final_position_error\":" + num(s.final_position_error) +
                       ",\"final_position_error_p90\":" + num(s.final_position_error_p90) +
                       ",\"final_angle_error\":" + num(s.final_angle_error) +
                       ",\"final_angle_error_p90\":" + num(s.final_angle_error_p90) + "}\n";
    fabrics::write_file_atomic(a.json, text);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  try {
    const fabrics::ProblemSet set = fabrics::load_problem_set(a.problems);
    const std::string robot = a.robot.empty() ? set.robot : a.robot;
    auto go = [&](const auto& model) { return run(model, set, a); };
    if (!a.urdf.empty()) {
      if (a.base.empty() || a.tip.empty()) usage("--urdf needs --base and --tip");
      return fabrics::with_urdf(a.urdf, a.base, a.tip, fabrics::UrdfOptions{}, go);
    }
    if (!fabrics::find_robot(robot))
      throw fabrics::Error("unknown robot '" + robot + "': use --robot " + fabrics::robot_names("|") + " or --urdf FILE --base LINK --tip LINK");
    return fabrics::with_robot(robot, go);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fabrics-eval: %s\n", e.what());
    return 1;
  }
}
