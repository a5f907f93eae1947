// The trainer's configuration, networks, policy description and policy evaluation compiled once
// (CMake target trainer_core; config.hpp declares them).
#include "config.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include <fabrics/io.hpp>
#include <ppo/actor_critic.hpp>
#include <fabrics/robots/registry.hpp>

namespace trainer {

namespace {
void check_keys(const nlohmann::json& j, const std::string& where, std::initializer_list<const char*> keys) {
  if (!j.is_object()) throw Error("config: '" + where + "' must be an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool ok = false;
    for (const char* k : keys) ok |= it.key() == k;
    if (!ok) throw Error("config: unknown field '" + (where.empty() ? "" : where + ".") + it.key() + "'");
  }
}
template <class T>
void get(const nlohmann::json& j, const char* key, T& out, const std::string& where) {
  if (!j.contains(key)) return;
  try {
    out = j.at(key).get<T>();
  } catch (const std::exception& e) {
    throw Error("config: field '" + (where.empty() ? "" : where + ".") + key + "': " + e.what());
  }
}
void get_vec3(const nlohmann::json& j, const char* key, Eigen::Vector3d& v, const std::string& where) {
  std::vector<double> a;
  get(j, key, a, where);
  if (!j.contains(key)) return;
  if (a.size() != 3) throw Error("config: field '" + where + "." + key + "' must have 3 numbers");
  v = Eigen::Vector3d(a[0], a[1], a[2]);
}
void grid_from_json(const nlohmann::json& j, Grid& g, const std::string& where) {
  check_keys(j, where, {"lo", "hi", "resolution"});
  get_vec3(j, "lo", g.lo, where);
  get_vec3(j, "hi", g.hi, where);
  get(j, "resolution", g.resolution, where);
}
nlohmann::json grid_to_json(const Grid& g) {
  return {{"lo", {g.lo.x(), g.lo.y(), g.lo.z()}}, {"hi", {g.hi.x(), g.hi.y(), g.hi.z()}}, {"resolution", g.resolution}};
}
}  // namespace

/// Reads an EnvConfig from \p j over the defaults of \p cfg. \throws Error naming an unknown or mistyped field.
void env_from_json(const nlohmann::json& j, EnvConfig& c) {
    check_keys(j, "env", {"policy_rate", "control_rate", "episode_time", "dynamics", "translation_scale", "rotation_scale",
                                "joint_action", "joint_posture_gain", "switch_threshold", "switch_deadline", "switch_to_pure_fabrics", "takeover", "stall_speed", "stall_progress", "stall_window", "bps", "bps_cap", "exploration_map", "explore", "success_threshold",
                                "success_reward", "dense_reward", "dense_weight", "intrinsic_reward", "intrinsic_weight",
                                "intrinsic_offset", "intrinsic_decay", "collision_penalty"});
  get(j, "policy_rate", c.policy_rate, "env");
  get(j, "control_rate", c.control_rate, "env");
  get(j, "episode_time", c.episode_time, "env");
  get(j, "dynamics", c.dynamics, "env");
  get(j, "translation_scale", c.translation_scale, "env");
  get(j, "rotation_scale", c.rotation_scale, "env");
  get(j, "joint_action", c.joint_action, "env");
  get(j, "joint_posture_gain", c.joint_posture_gain, "env");
  get(j, "switch_threshold", c.switch_threshold, "env");
  get(j, "switch_deadline", c.switch_deadline, "env");
  get(j, "switch_to_pure_fabrics", c.switch_to_pure_fabrics, "env");
  get(j, "takeover", c.takeover, "env");
  get(j, "stall_speed", c.stall_speed, "env");
  get(j, "stall_progress", c.stall_progress, "env");
  get(j, "stall_window", c.stall_window, "env");
  if (j.contains("bps")) grid_from_json(j["bps"], c.bps, "env.bps");
  get(j, "bps_cap", c.bps_cap, "env");
  get(j, "exploration_map", c.exploration_map, "env");
  if (j.contains("explore")) grid_from_json(j["explore"], c.explore, "env.explore");
  get(j, "success_threshold", c.success_threshold, "env");
  get(j, "success_reward", c.success_reward, "env");
  get(j, "dense_reward", c.dense_reward, "env");
  get(j, "dense_weight", c.dense_weight, "env");
  get(j, "intrinsic_reward", c.intrinsic_reward, "env");
  get(j, "intrinsic_weight", c.intrinsic_weight, "env");
  get(j, "intrinsic_offset", c.intrinsic_offset, "env");
  get(j, "intrinsic_decay", c.intrinsic_decay, "env");
  get(j, "collision_penalty", c.collision_penalty, "env");
}

/// The JSON of \p c (all fields; env_from_json reads it back to the same configuration).
nlohmann::json env_to_json(const EnvConfig& c) {
  return {{"policy_rate", c.policy_rate},       {"control_rate", c.control_rate},
          {"episode_time", c.episode_time},     {"dynamics", c.dynamics},
          {"translation_scale", c.translation_scale}, {"rotation_scale", c.rotation_scale},
          {"joint_action", c.joint_action},     {"joint_posture_gain", c.joint_posture_gain},
          {"switch_threshold", c.switch_threshold},
          {"switch_deadline", c.switch_deadline},       {"switch_to_pure_fabrics", c.switch_to_pure_fabrics},
          {"takeover", c.takeover},           {"stall_speed", c.stall_speed},
          {"stall_progress", c.stall_progress}, {"stall_window", c.stall_window},
          {"bps", grid_to_json(c.bps)},
          {"bps_cap", c.bps_cap},               {"exploration_map", c.exploration_map},
          {"explore", grid_to_json(c.explore)}, {"success_threshold", c.success_threshold},
          {"success_reward", c.success_reward}, {"dense_reward", c.dense_reward},
          {"dense_weight", c.dense_weight},     {"intrinsic_reward", c.intrinsic_reward},
          {"intrinsic_weight", c.intrinsic_weight}, {"intrinsic_offset", c.intrinsic_offset},
          {"intrinsic_decay", c.intrinsic_decay}, {"collision_penalty", c.collision_penalty}};
}

/// Reads a TrainerConfig from JSON text \p text (\p source names it in errors).
/// \throws Error naming the source and the field at fault.
TrainerConfig config_from_json(const std::string& text, const std::string& source) {
    TrainerConfig c;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw Error("'" + source + "': not JSON: " + e.what());
  }
  try {
    check_keys(j, "", {"robot", "envs", "threads", "total_steps", "seed", "network", "mlp_hidden", "ppo", "env", "mix",
                               "dataset", "pool_size", "eval_problems", "eval_limit", "eval_every", "checkpoint_every",
                               "curriculum", "curriculum_threshold", "curriculum_max_steps", "switch_bias", "demonstrations"});
    get(j, "robot", c.robot, "");
    get(j, "envs", c.envs, "");
    get(j, "threads", c.threads, "");
    get(j, "total_steps", c.total_steps, "");
    get(j, "seed", c.seed, "");
    std::string net = "mlp";
    get(j, "network", net, "");
    if (net != "mlp" && net != "cnn") throw Error("config: field 'network' must be \"mlp\" or \"cnn\", got \"" + net + "\"");
    c.network = net == "cnn" ? NetworkKind::kCnn : NetworkKind::kMlp;
    get(j, "mlp_hidden", c.mlp_hidden, "");
    if (j.contains("ppo")) {
      const auto& p = j["ppo"];
      check_keys(p, "ppo", {"horizon", "epochs", "minibatch_size", "lr", "gamma", "lambda", "entropy", "kl_target",
                                    "schedule", "log_std_init", "scale_rewards"});
      get(p, "horizon", c.ppo.horizon, "ppo");
      get(p, "epochs", c.ppo.epochs, "ppo");
      get(p, "minibatch_size", c.ppo.minibatch_size, "ppo");
      get(p, "lr", c.ppo.lr, "ppo");
      get(p, "gamma", c.ppo.gamma, "ppo");
      get(p, "lambda", c.ppo.lambda, "ppo");
      get(p, "entropy", c.ppo.loss.entropy_coef, "ppo");
      get(p, "kl_target", c.ppo.kl_target, "ppo");
      get(p, "log_std_init", c.ppo.log_std_init, "ppo");
      get(p, "scale_rewards", c.ppo.scale_rewards, "ppo");
      std::string s = "adaptive";
      get(p, "schedule", s, "ppo");
      if (s == "adaptive") c.ppo.schedule = ppo::LrSchedule::kAdaptiveKl;
      else if (s == "linear") c.ppo.schedule = ppo::LrSchedule::kLinear;
      else if (s == "constant") c.ppo.schedule = ppo::LrSchedule::kConstant;
      else throw Error("config: field 'ppo.schedule' must be adaptive, linear or constant");
    }
    if (j.contains("env")) env_from_json(j["env"], c.env);
    if (j.contains("mix")) {
      c.mix.clear();
      get(j, "mix", c.mix, "");
    }
    get(j, "dataset", c.dataset, "");
    get(j, "pool_size", c.pool_size, "");
    if (j.contains("eval_problems") && j["eval_problems"].is_string()) c.eval_problems = {j["eval_problems"].get<std::string>()};
    else get(j, "eval_problems", c.eval_problems, "");
    get(j, "eval_limit", c.eval_limit, "");
    get(j, "eval_every", c.eval_every, "");
    get(j, "checkpoint_every", c.checkpoint_every, "");
    get(j, "curriculum", c.curriculum, "");
    get(j, "curriculum_threshold", c.curriculum_threshold, "");
    get(j, "curriculum_max_steps", c.curriculum_max_steps, "");
    get(j, "switch_bias", c.switch_bias, "");
    if (j.contains("demonstrations")) {
      const auto& d = j["demonstrations"];
      check_keys(d, "demonstrations", {"problems", "planning_time", "lookahead", "plan_direct", "plans", "plan_to_pose", "fallback_plans", "stuck_speed", "stuck_time", "seed", "file", "extends", "epochs",
                                       "minibatch_size", "lr", "log_std", "validation_fraction", "weight_decay", "input_noise", "critic_warmup_updates", "dagger_rounds"});
      get(d, "problems", c.demos.problems, "demonstrations");
      get(d, "planning_time", c.demos.planning_time, "demonstrations");
      get(d, "lookahead", c.demos.lookahead, "demonstrations");
      get(d, "plan_direct", c.demos.plan_direct, "demonstrations");
      get(d, "plans", c.demos.plans, "demonstrations");
      get(d, "plan_to_pose", c.demos.plan_to_pose, "demonstrations");
      get(d, "fallback_plans", c.demos.fallback_plans, "demonstrations");
      get(d, "stuck_speed", c.demos.stuck_speed, "demonstrations");
      get(d, "stuck_time", c.demos.stuck_time, "demonstrations");
      get(d, "seed", c.demos.seed, "demonstrations");
      get(d, "file", c.demo_file, "demonstrations");
      get(d, "extends", c.demo_extends, "demonstrations");
      get(d, "epochs", c.clone.epochs, "demonstrations");
      get(d, "minibatch_size", c.clone.minibatch_size, "demonstrations");
      get(d, "lr", c.clone.lr, "demonstrations");
      get(d, "log_std", c.clone.log_std, "demonstrations");
      get(d, "validation_fraction", c.clone.validation_fraction, "demonstrations");
      get(d, "weight_decay", c.clone.weight_decay, "demonstrations");
      get(d, "input_noise", c.clone.input_noise, "demonstrations");
      get(d, "critic_warmup_updates", c.critic_warmup_updates, "demonstrations");
      get(d, "dagger_rounds", c.demos.dagger_rounds, "demonstrations");
    }
  } catch (const Error& e) {
    throw Error("'" + source + "': " + e.what());
  }
  auto fail = [&](const std::string& m) { throw Error("'" + source + "': " + m); };
  if (!fabrics::find_robot(c.robot)) fail("field 'robot' must name a bundled robot (" + fabrics::robot_names() + ")");
  if (c.envs < 1) fail("field 'envs' must be at least 1");
  if (c.threads < 1) fail("field 'threads' must be at least 1");
  if (c.total_steps < 1) fail("field 'total_steps' must be positive");
  if (c.pool_size < 1) fail("field 'pool_size' must be positive");
  if (!std::isfinite(c.switch_bias)) fail("field 'switch_bias' must be finite");
  if (c.demos.dagger_rounds < 0) fail("field 'demonstrations.dagger_rounds' must be >= 0");
  if (c.critic_warmup_updates < 0) fail("field 'demonstrations.critic_warmup_updates' must be >= 0");
  if (c.demos.problems < 0) fail("field 'demonstrations.problems' must be >= 0");
  if (!(c.demos.planning_time > 0)) fail("field 'demonstrations.planning_time' must be positive");
  if (!(c.demos.lookahead > 0)) fail("field 'demonstrations.lookahead' must be positive");
  if (c.demos.plans < 1) fail("field 'demonstrations.plans' must be at least 1");
  if (!(c.demos.stuck_speed >= 0 && std::isfinite(c.demos.stuck_speed))) fail("field 'demonstrations.stuck_speed' must be >= 0");
  if (!(c.demos.stuck_time > 0)) fail("field 'demonstrations.stuck_time' must be positive");
  if (c.demos.fallback_plans && !c.env.takeover) fail("field 'demonstrations.fallback_plans' needs env.takeover true (the takeover expert's)");
  if (c.env.takeover && !c.env.switch_to_pure_fabrics) fail("field 'env.takeover' needs env.switch_to_pure_fabrics true");
  if (!std::isfinite(c.env.stall_speed)) fail("field 'env.stall_speed' must be finite (negative: off)");
  if (c.env.stall_speed >= 0 && !c.env.takeover) fail("field 'env.stall_speed' needs env.takeover true");
  if (!std::isfinite(c.env.stall_progress)) fail("field 'env.stall_progress' must be finite (negative: off)");
  if (c.env.stall_progress >= 0 && c.env.stall_speed < 0) fail("field 'env.stall_progress' needs env.stall_speed on");
  if (!(c.env.stall_window > 0 && std::isfinite(c.env.stall_window))) fail("field 'env.stall_window' must be positive (s)");
  if (c.env.takeover && c.demos.problems > 0 && c.demos.plan_direct) fail("field 'env.takeover': its expert has no demonstrations.plan_direct");
  if (c.demos.problems > 0 && !c.env.joint_action) fail("field 'demonstrations' needs env.joint_action true (the expert sets the joint target)");
  try {
    c.clone.validate();
  } catch (const std::exception& e) {
    fail(std::string("field 'demonstrations': ") + e.what());
  }
  if (c.mix.empty()) fail("field 'mix' is empty");
  for (const auto& [family, w] : c.mix) {
    bool known = family == "dataset";
    for (const char* f : fabrics::scene_families()) known |= family == f;
    if (!known) fail("field 'mix': unknown family '" + family + "'");
    if (!(w >= 0 && std::isfinite(w))) fail("field 'mix." + family + "' must be a non-negative weight");
    if (family == "dataset" && w > 0 && c.dataset.empty()) fail("field 'mix.dataset' is set but 'dataset' lists no files");
  }
  c.ppo.threads = c.threads;
  c.ppo.seed = c.seed;
  return c;
}

/// Makes \p ac's switch output a constant (see config.hpp).
void reset_switch_output(ppo::ActorCritic<float>& ac, double bias) {
  // The actor's output layer is its last Linear: its last two tensors, weight [A, in] (row-major) and
  // bias [A]; the actor's offsets are ac.params()'s (it comes first).
  const Eigen::Index A = ac.act_dim();
  const std::vector<ppo::TensorInfo>& t = ac.actor().tensors();
  const std::size_t n = t.size();
  if (n < 2 || t[n - 2].shape.size() != 2 || t[n - 2].shape[0] != A || t[n - 1].shape != std::vector<Eigen::Index>{A})
    throw Error("reset_switch_output: the actor has no output layer of " + std::to_string(A) + " actions");
  const Eigen::Index in = t[n - 2].shape[1];
  ac.params().segment(t[n - 2].offset + (A - 1) * in, in).setZero();
  ac.params()[t[n - 1].offset + A - 1] = static_cast<float>(bias);
}

/// Reads a config file (see config_from_json). \throws Error naming the file.
TrainerConfig load_config(const std::string& path) {
  return config_from_json(fabrics::read_file(path, "config file"), path);
}

/// Widths of the observation's blocks for a robot with \p joints joints and \p spheres spheres.
ppo::ThesisInputs thesis_inputs(const EnvConfig& c, Eigen::Index obs_dim) {
  ppo::ThesisInputs in;
  const Eigen::Index R = c.bps.resolution, E = c.explore.resolution;
  in.bps = {3, R, R, R};
  in.explore = c.exploration_map ? ppo::Volume{1, E, E, E} : ppo::Volume{0, E, E, E};
  in.proprio = obs_dim - in.bps.size() - in.explore_size();
  return in;
}

namespace {
// The thesis's 3D-CNN on the configured grids; a grid too coarse for its kernels is refused naming
// the config fields (the thesis's grids, 16³ and 20³, fit).
std::unique_ptr<ppo::Layer<float>> thesis_cnn(const EnvConfig& c, Eigen::Index obs_dim, Eigen::Index out, double gain) {
  try {
    return ppo::thesis_network<float>(thesis_inputs(c, obs_dim), out, gain);
  } catch (const std::exception& e) {
    throw Error("network \"cnn\": the thesis's 3D-CNN does not fit env.bps.resolution " + std::to_string(c.bps.resolution) +
                (c.exploration_map ? " and env.explore.resolution " + std::to_string(c.explore.resolution) : std::string()) +
                " (" + e.what() + "); the thesis uses 16 and 20");
  }
}
}  // namespace

/// The actor network (outputs the action mean) for observation width \p obs_dim.
std::unique_ptr<ppo::Layer<float>> make_actor(NetworkKind kind, const std::vector<Eigen::Index>& hidden, const EnvConfig& c,
                                                     Eigen::Index obs_dim, Eigen::Index act_dim) {
  if (kind == NetworkKind::kCnn) return thesis_cnn(c, obs_dim, act_dim, 0.01);
  return ppo::mlp<float>(obs_dim, hidden, act_dim, ppo::Activation::kELU, 0.01);
}
/// The critic network (outputs the value).
std::unique_ptr<ppo::Layer<float>> make_critic(NetworkKind kind, const std::vector<Eigen::Index>& hidden, const EnvConfig& c,
                                                      Eigen::Index obs_dim) {
  if (kind == NetworkKind::kCnn) return thesis_cnn(c, obs_dim, 1, 1.0);
  return ppo::mlp<float>(obs_dim, hidden, 1, ppo::Activation::kELU, 1.0);
}

/// Writes \p info to \p path atomically.
void save_policy_info(const std::string& path, const PolicyInfo& info) {
  nlohmann::json j = {{"format", "fabrics-trainer-policy"},
                      {"robot", info.robot},
                      {"network", info.network == NetworkKind::kCnn ? "cnn" : "mlp"},
                      {"mlp_hidden", info.mlp_hidden},
                      {"env", env_to_json(info.env)}};
  if (!info.ensemble.empty()) {  // relative to the description's folder, as load_policy_info reads them
    nlohmann::json members = nlohmann::json::array();
    const std::filesystem::path dir = std::filesystem::absolute(std::filesystem::path(path)).parent_path();
    for (const std::string& m : info.ensemble) members.push_back(std::filesystem::absolute(m).lexically_relative(dir).generic_string());
    j["ensemble"] = members;
  }
  fabrics::write_file_atomic(path, j.dump(2) + "\n");
}

/// Reads `<policy>.json`. \throws Error naming the file and field.
PolicyInfo load_policy_info(const std::string& path) {
  const std::string text = fabrics::read_file(path, "policy description (written beside the policy by the trainer)");
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (j.value("format", "") != "fabrics-trainer-policy") throw Error("field 'format' is not \"fabrics-trainer-policy\"");
    PolicyInfo p;
    p.robot = j.at("robot").get<std::string>();
    const std::string net = j.at("network").get<std::string>();
    if (net != "mlp" && net != "cnn") throw Error("field 'network' must be mlp or cnn");
    p.network = net == "cnn" ? NetworkKind::kCnn : NetworkKind::kMlp;
    p.mlp_hidden = j.at("mlp_hidden").get<std::vector<Eigen::Index>>();
    env_from_json(j.at("env"), p.env);
    for (const auto& k : j.items())
      if (k.key() != "format" && k.key() != "robot" && k.key() != "network" && k.key() != "mlp_hidden" && k.key() != "env" && k.key() != "ensemble")
        throw Error("unknown field '" + k.key() + "'");
    if (j.contains("ensemble")) {
      if (!j["ensemble"].is_array() || j["ensemble"].empty()) throw Error("field 'ensemble' must be a non-empty list of policy files");
      const std::filesystem::path dir = std::filesystem::path(path).parent_path();
      for (const auto& m : j["ensemble"]) {
        if (!m.is_string() || m.get<std::string>().empty()) throw Error("field 'ensemble' must list policy files (strings)");
        p.ensemble.push_back((dir / m.get<std::string>()).string());
      }
    }
    p.env.keypoints = fabrics::KeypointBox::for_robot(p.robot);  // as the trainer set it (not in the file: the robot's)
    return p;
  } catch (const std::exception& e) {
    throw Error("'" + path + "': " + e.what());
  }
}


/// The policy \p policy_path describes, its ensemble's members averaged in. \throws Error naming the file.
std::unique_ptr<ppo::Policy> load_policy(const PolicyInfo& info, const std::string& policy_path, Eigen::Index obs_dim, Eigen::Index act_dim) {
  auto actor = [&] { return make_actor(info.network, info.mlp_hidden, info.env, obs_dim, act_dim); };
  if (info.ensemble.empty()) return std::make_unique<ppo::Policy>(actor(), policy_path);
  std::vector<std::string> paths{policy_path};
  paths.insert(paths.end(), info.ensemble.begin(), info.ensemble.end());
  return std::make_unique<ppo::Policy>(actor, paths);
}

/// Rolls \p policy out on \p problem in \p env: one deterministic action per policy step until the
/// episode ends (collision or time). reaction_time of the result is the median wall time of one
/// policy inference plus the BPS update (the fabric's own step time is fabrics-eval's figure).
template <int N>
fabrics::ProblemResult rollout_policy(FabricEnv<N>& env, ppo::Policy& policy, const fabrics::Problem& problem,
                                      fabrics::Recording* rec) {
  env.set_recording(rec);
  Eigen::VectorXf obs = env.reset_to(problem), action(env.act_dim());
  std::vector<double> times;
  times.reserve(env.max_actions());
  double bps = env.last_bps_seconds();
  for (;;) {
    const auto t0 = std::chrono::steady_clock::now();
    policy.act(obs, action);
    times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() + bps);
    ppo::StepResult r = env.step(action);
    bps = env.last_bps_seconds();
    if (r.terminated || r.truncated || env.result().success_strict) break;  // as evaluate_problem: stop at the goal
    obs = std::move(r.observation);
  }
  env.set_recording(nullptr);
  if (rec) rec->step_times.assign(times.begin(), times.end());
  fabrics::ProblemResult res = env.result();
  std::sort(times.begin(), times.end());
  res.reaction_time = times.empty() ? 0 : times[times.size() / 2];
  return res;
}

/// Rolls the exported policy \p policy_path (with its description \p info) out on the first \p limit
/// problems of \p problems (all if negative) over \p jobs threads, each with its own environment and
/// policy copy. Results are in problem order and do not depend on \p jobs. With \p recordings, each
/// rollout's motion is recorded there (resized to the problem count).
template <int N>
std::vector<fabrics::ProblemResult> evaluate_policy(std::shared_ptr<const fabrics::RobotModel<N>> model, const PolicyInfo& info,
                                                    const std::string& policy_path, const std::vector<fabrics::Problem>& problems,
                                                    int limit, int jobs, std::vector<fabrics::Recording>* recordings) {
  const int n = limit >= 0 ? std::min<int>(limit, static_cast<int>(problems.size())) : static_cast<int>(problems.size());
  std::vector<fabrics::ProblemResult> results(n);
  if (recordings) recordings->assign(static_cast<std::size_t>(n), fabrics::Recording());
  std::vector<std::string> errors(std::max(jobs, 1));
  std::atomic<int> next{0};
  auto worker = [&](int w) {
    try {
      FabricEnv<N> env(model, info.env);
      const std::unique_ptr<ppo::Policy> policy = load_policy(info, policy_path, env.obs_dim(), env.act_dim());
      for (int i; (i = next++) < n;)
        results[i] = rollout_policy(env, *policy, problems[i], recordings ? &(*recordings)[static_cast<std::size_t>(i)] : nullptr);
    } catch (const std::exception& e) {
      errors[w] = e.what();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j) pool.emplace_back(worker, j);
  worker(0);
  for (auto& t : pool) t.join();
  for (const auto& e : errors)
    if (!e.empty()) throw Error("evaluate_policy: " + e);
  return results;
}


template fabrics::ProblemResult rollout_policy<6>(FabricEnv<6>&, ppo::Policy&, const fabrics::Problem&, fabrics::Recording*);
template fabrics::ProblemResult rollout_policy<7>(FabricEnv<7>&, ppo::Policy&, const fabrics::Problem&, fabrics::Recording*);
template std::vector<fabrics::ProblemResult> evaluate_policy<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const PolicyInfo&,
                                                                const std::string&, const std::vector<fabrics::Problem>&, int, int,
                                                                std::vector<fabrics::Recording>*);
template std::vector<fabrics::ProblemResult> evaluate_policy<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const PolicyInfo&,
                                                                const std::string&, const std::vector<fabrics::Problem>&, int, int,
                                                                std::vector<fabrics::Recording>*);

}  // namespace trainer
