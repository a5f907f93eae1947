// Planner demonstrations in FabricEnv's action space (demonstrations.hpp), compiled into the
// trainer executable (it links fabrics_planner where OMPL is found).
#include "demonstrations.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <thread>

#include <fabrics/plan/path.hpp>
#include <fabrics/sim/evaluation.hpp>
#include <ppo/policy.hpp>
#include <ppo/serialization.hpp>

namespace trainer {

namespace detail {
// One problem's samples (not in the anonymous namespace: the jobs of the exported templates below
// hold them, and a member whose type has internal linkage draws g++'s -Wsubobject-linkage).
struct Episode {
  std::vector<Eigen::VectorXf> obs, act, w;
  bool direct = false, planned = false, plan_failed = false, kept = false;
  std::vector<double> path;  // the kept plan, flattened
};
}  // namespace detail

namespace {

using detail::Episode;

// The samples of \p eps, in order, as matrices of \p env's sizes.
template <class Env>
Demonstrations gather(const std::vector<Episode>& eps, const Env& env) {
  Demonstrations d;
  Eigen::Index total = 0;
  for (const Episode& e : eps) total += static_cast<Eigen::Index>(e.obs.size());
  d.obs.resize(env.obs_dim(), total), d.actions.resize(env.act_dim(), total), d.weights.resize(env.act_dim(), total);
  Eigen::Index k = 0;
  for (const Episode& e : eps)
    for (std::size_t s = 0; s < e.obs.size(); ++s, ++k) d.obs.col(k) = e.obs[s], d.actions.col(k) = e.act[s], d.weights.col(k) = e.w[s];
  return d;
}

// Runs \p n jobs over \p threads threads; \p job(i, w) with worker index w. Rethrows the first error.
template <class F>
void parallel(int n, int threads, const char* what, F&& job) {
  std::vector<std::string> errors(static_cast<std::size_t>(std::max(threads, 1)));
  std::atomic<int> next{0};
  auto worker = [&](int w) {
    try {
      job.init(w);
      for (int i; (i = next++) < n;) job(i, w);
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(w)] = e.what();
      next = n;
    }
  };
  std::vector<std::thread> ts;
  for (int j = 1; j < threads; ++j) ts.emplace_back(worker, j);
  worker(0);
  for (auto& t : ts) t.join();
  for (const auto& e : errors)
    if (!e.empty()) throw Error(std::string(what) + ": " + e);
}

// The action that moves the hand toward \p X_target and sets the joint target \p q: the inverse of
// FabricEnv::apply_action's mapping, clipped to ±1.
template <int N>
Eigen::VectorXf carrot_action(const fabrics::RobotModel<N>& model, const EnvConfig& c, const Eigen::Isometry3d& X,
                              const Eigen::Isometry3d& X_target, const fabrics::Vec<N>& q, bool switch_on, Eigen::Index act_dim) {
  Eigen::VectorXf a = Eigen::VectorXf::Zero(act_dim);
  const Eigen::Vector3d dp = (X_target.translation() - X.translation()) / c.translation_scale;
  const Eigen::AngleAxisd r(X_target.linear() * X.linear().transpose());
  const Eigen::Vector3d dr = r.axis() * r.angle() / c.rotation_scale;
  for (int k = 0; k < 3; ++k) a[k] = static_cast<float>(std::clamp(dp[k], -1.0, 1.0)), a[3 + k] = static_cast<float>(std::clamp(dr[k], -1.0, 1.0));
  for (int j = 0; j < N; ++j) {
    const double lo = std::isfinite(model.q_min[j]) ? model.q_min[j] : -M_PI;
    const double hi = std::isfinite(model.q_max[j]) ? model.q_max[j] : M_PI;
    a[6 + j] = static_cast<float>(std::clamp(2.0 * (q[j] - lo) / (hi - lo) - 1.0, -1.0, 1.0));
  }
  a[act_dim - 1] = switch_on ? 1.0f : -1.0f;
  return a;
}

// The expert's action at the env's arm configuration: \p follower's carrot (advanced from the arm's
// configuration) as carrot_action, the switch −1, or +1 with \p finish or at the path's end, which
// \p end reports.
template <int N>
Eigen::VectorXf carrot_from_here(const fabrics::RobotModel<N>& model, const FabricEnv<N>& env, fabrics::PathFollower<N>& follower,
                                 fabrics::KinematicsData<N>& kin, int frame, bool finish, bool& end) {
  const fabrics::Vec<N> carrot = follower.update(env.fabric_state().q);
  end = follower.at_end();
  fabrics::forward_kinematics(model, kin, carrot);
  const Eigen::Isometry3d X_c = fabrics::frame_pose(model, kin, frame);
  fabrics::forward_kinematics(model, kin, env.fabric_state().q);
  const Eigen::Isometry3d X = fabrics::frame_pose(model, kin, frame);
  return carrot_action(model, env.config(), X, X_c, carrot, end || finish, env.act_dim());
}

// A vector of \p A zeros with its last entry (the switch) \p v: the switch action ±1 with the other
// actions 0, or the weights of a sample that teaches the switch alone.
Eigen::VectorXf switch_only(Eigen::Index A, float v) {
  Eigen::VectorXf a = Eigen::VectorXf::Zero(A);
  a[A - 1] = v;
  return a;
}

// Whether the env's episode reached the goal (keypoint threshold) without a contact.
template <int N>
bool reached_goal(const FabricEnv<N>& env) {
  return env.result().success_keypoint && !env.result().collision_world && !env.result().collision_self;
}

// Whether a roll-out stops after the step that returned \p r: the episode ended (a contact, the
// time) or the hand reached the goal strictly (the rest would only hold it there).
template <int N>
bool rollout_over(const FabricEnv<N>& env, const ppo::StepResult& r) {
  return r.terminated || r.truncated || env.result().success_strict;
}

// Pure fabrics drives (the switch on) until strict success, a contact or the episode's end.
template <int N>
void finish_with_fabric(FabricEnv<N>& env) {
  const Eigen::VectorXf on = switch_only(env.act_dim(), 1.0f);
  for (;;) {
    const ppo::StepResult r = env.step(on);
    if (rollout_over(env, r)) break;
  }
}

// Every plan found of config.plans RRT-Connect tries from \p from to the problem's goal, in the
// evaluator's collision model of \p problem's world, shortest (joint-space length) first; plans of
// equal length keep the order found. DemoConfig::fallback_plans follows them in this order.
template <int N>
std::vector<fabrics::PlanResult<N>> plans_by_length(const fabrics::RobotModel<N>& model, const fabrics::Problem& problem, const fabrics::Vec<N>& from,
                                                    int frame, const DemoConfig& config) {
  fabrics::EvalOptions eo;
  const fabrics::World world = fabrics::rollout_world(model, problem, eo);
  fabrics::PlannerOptions popt;
  popt.planner = fabrics::PlannerKind::kRrtConnect;
  popt.time = config.planning_time;
  popt.seed = config.seed;
  popt.plan_to_pose = config.plan_to_pose;
  std::vector<fabrics::PlanResult<N>> found;
  for (int k = 0; k < config.plans; ++k) {
    fabrics::PlanResult<N> plan = fabrics::plan_joint_path<N>(model, world, from, problem.goal.configuration, problem.goal.X_BG, frame, popt);
    if (plan.success) found.push_back(std::move(plan));
  }
  std::stable_sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.length < b.length; });
  return found;
}

// The best of config.plans plans (DemoConfig::plans: the shortest); success false where none was found.
template <int N>
fabrics::PlanResult<N> best_plan(const fabrics::RobotModel<N>& model, const fabrics::Problem& problem, const fabrics::Vec<N>& from, int frame,
                                 const DemoConfig& config) {
  std::vector<fabrics::PlanResult<N>> found = plans_by_length(model, problem, from, frame, config);
  return found.empty() ? fabrics::PlanResult<N>{} : std::move(found.front());
}

// Follows \p plan from the env's current state (observation \p obs) with the carrot action until the
// path's end, then lets the fabric finish; the samples go to \p trail: every action weighed (the
// switch −1, then +1 once at the end), or with \p hand_only the hand and joint actions alone until
// the end (a problem pure fabrics solves: its switch is pure fabrics'). Returns whether the goal
// was reached without a contact.
template <int N>
bool follow_plan(const fabrics::RobotModel<N>& model, FabricEnv<N>& env, const fabrics::PlanResult<N>& plan, int frame, const DemoConfig& config,
                 Eigen::VectorXf obs, bool hand_only, Episode& trail) {
  const Eigen::Index A = env.act_dim();
  const Eigen::VectorXf only_switch = switch_only(A, 1.0f), all = Eigen::VectorXf::Ones(A);
  Eigen::VectorXf hand = all;
  hand[A - 1] = 0.0f;
  fabrics::PathFollower<N> follower(plan.path, config.lookahead);
  fabrics::KinematicsData<N> kin(model);
  for (;;) {
    bool end = false;
    const Eigen::VectorXf a = carrot_from_here(model, env, follower, kin, frame, false, end);
    if (!hand_only) trail.obs.push_back(obs), trail.act.push_back(a), trail.w.push_back(end ? only_switch : all);
    else if (!end) trail.obs.push_back(obs), trail.act.push_back(a), trail.w.push_back(hand);
    const ppo::StepResult r = env.step(a);
    if (end || r.terminated || r.truncated) {
      if (end && !r.terminated && !r.truncated) finish_with_fabric(env);  // the fabric finishes: roll the rest out to score it
      break;
    }
    obs = r.observation;
  }
  return reached_goal(env);
}

// Moves \p trail's samples to the end of \p ep's.
void take_samples(Episode& ep, Episode& trail) {
  ep.obs.insert(ep.obs.end(), trail.obs.begin(), trail.obs.end());
  ep.act.insert(ep.act.end(), trail.act.begin(), trail.act.end());
  ep.w.insert(ep.w.end(), trail.w.begin(), trail.w.end());
}

template <int N>
void keep_path(Episode& ep, const fabrics::PlanResult<N>& plan) {
  for (const fabrics::Vec<N>& q : plan.path) ep.path.insert(ep.path.end(), q.data(), q.data() + N);
}

// EnvConfig::takeover's expert (demonstrations.hpp): pure fabrics until it stalls, then the plan.
template <int N>
Episode demonstrate_takeover(const fabrics::RobotModel<N>& model, FabricEnv<N>& env, const fabrics::Problem& problem, const DemoConfig& config) {
  Episode ep;
  const Eigen::Index A = env.act_dim();
  const Eigen::VectorXf on = switch_only(A, 1.0f), off = switch_only(A, -1.0f), only_switch = on;
  const double policy_dt = 1.0 / env.config().policy_rate;
  std::vector<Eigen::VectorXf> seen;  // pure fabrics' observations, one per policy step
  int stall = -1;                     // the first policy step at which it stalls
  Eigen::VectorXf obs = env.reset_to(problem);
  for (int k = 0;; ++k) {
    // the hand's error as of the last fabric step (the start's is not measured: k = 0 never stalls)
    const bool near = env.result().final_keypoint_error < env.config().success_threshold;
    if (stall < 0 && k > 0 && !near && (env.fabric_state().qd.norm() < config.stuck_speed || k * policy_dt >= config.stuck_time)) stall = k;
    seen.push_back(obs);
    const ppo::StepResult r = env.step(on);
    if (rollout_over(env, r)) break;
    obs = r.observation;
  }
  if (reached_goal(env)) {
    ep.direct = ep.kept = true;  // the fabric's own route: keep it at every state
    for (const Eigen::VectorXf& o : seen) ep.obs.push_back(o), ep.act.push_back(on), ep.w.push_back(only_switch);
    return ep;
  }
  ep.planned = true;
  if (stall < 0) return ep;  // it failed (a contact) before it stalled: nothing to take over
  Episode trail;
  // Pure fabrics' own states from the stall on are "take over" labels (the switch alone): where the
  // fabric fails, every state it stalls in says so, as every state of a route it finishes says
  // "keep" (above), so a state both kinds pass through is labelled by how often each happens. The
  // states before the stall are "keep" labels; the replay (deterministic) brings the env back to
  // the stall, once per plan followed.
  auto replay_to_stall = [&] {
    trail = {};
    for (std::size_t k = static_cast<std::size_t>(stall) + 1; k < seen.size(); ++k) trail.obs.push_back(seen[k]), trail.act.push_back(off), trail.w.push_back(only_switch);
    obs = env.reset_to(problem);
    for (int k = 0; k < stall; ++k) {
      trail.obs.push_back(seen[static_cast<std::size_t>(k)]), trail.act.push_back(on), trail.w.push_back(only_switch);
      obs = env.step(on).observation;
    }
  };
  replay_to_stall();
  const int frame = model.frame_index(problem.goal.frame);
  std::vector<fabrics::PlanResult<N>> plans = plans_by_length(model, problem, env.fabric_state().q, frame, config);
  if (!config.fallback_plans && plans.size() > 1) plans.resize(1);  // the shortest alone
  if (plans.empty()) {
    ep.plan_failed = true;
    return ep;
  }
  for (std::size_t i = 0; i < plans.size(); ++i) {  // the shortest first; with fallback_plans the next where a rollout fails
    if (i > 0) replay_to_stall();
    if (!follow_plan(model, env, plans[i], frame, config, obs, false, trail)) continue;
    ep.kept = true;
    take_samples(ep, trail);
    keep_path(ep, plans[i]);
    return ep;
  }
  return ep;
}

template <int N>
Episode demonstrate_one(const fabrics::RobotModel<N>& model, FabricEnv<N>& env, const fabrics::Problem& problem, const DemoConfig& config) {
  if (env.config().takeover) return demonstrate_takeover(model, env, problem, config);
  Episode ep;
  const Eigen::VectorXf on = switch_only(env.act_dim(), 1.0f), only_switch = on;
  {  // pure fabrics: the switch at the first step
    const Eigen::VectorXf obs0 = env.reset_to(problem);
    finish_with_fabric(env);
    if (reached_goal(env)) {
      ep.direct = ep.kept = true;
      ep.obs.push_back(obs0), ep.act.push_back(on), ep.w.push_back(only_switch);
      if (!config.plan_direct) return ep;
    }
  }
  ep.planned = !ep.direct;
  const int frame = model.frame_index(problem.goal.frame);
  const fabrics::Vec<N> start = Eigen::Map<const fabrics::Vec<N>>(problem.start.data());
  const fabrics::PlanResult<N> plan = best_plan(model, problem, start, frame, config);
  if (!plan.success) {
    ep.plan_failed = !ep.direct;
    return ep;
  }
  Episode trail;  // this rollout's samples
  const Eigen::VectorXf obs = env.reset_to(problem);
  if (!follow_plan(model, env, plan, frame, config, obs, ep.direct, trail)) return ep;  // a direct problem keeps its "switch now" sample
  ep.kept = true;
  take_samples(ep, trail);
  keep_path(ep, plan);
  return ep;
}

}  // namespace

template <int N>
Demonstrations demonstrate(std::shared_ptr<const fabrics::RobotModel<N>> model, const EnvConfig& env_config,
                           const std::vector<fabrics::Problem>& pool, const DemoConfig& config, int threads) {
#ifndef FABRICS_HAVE_OMPL
  (void)model, (void)env_config, (void)pool, (void)config, (void)threads;
  throw Error("demonstrations: this trainer was built without the planner (install libompl-dev and rebuild)");
#else
  if (!env_config.joint_action) throw Error("demonstrations: need env.joint_action true (the expert sets the joint target)");
  if (!(config.planning_time > 0) || !(config.lookahead > 0)) throw Error("demonstrations: planning_time and lookahead must be positive");
  if (config.plans < 1) throw Error("demonstrations: plans must be at least 1");
  if (env_config.takeover && !(config.stuck_speed >= 0 && config.stuck_time > 0))
    throw Error("demonstrations: stuck_speed must be >= 0 and stuck_time positive");
  if (env_config.takeover && config.plan_direct) throw Error("demonstrations: env.takeover's expert has no plan_direct");
  if (!env_config.takeover && config.fallback_plans) throw Error("demonstrations: fallback_plans is the env.takeover expert's");
  const auto t0 = std::chrono::steady_clock::now();
  const int n = std::min<int>(config.problems, static_cast<int>(pool.size()));
  std::vector<Episode> eps(static_cast<std::size_t>(n));
  // The expert watches pure fabrics as it is: EnvConfig::stall_speed's rule would hand its
  // "keep the fabric" roll-out to the (zero) hand actions at the stall it is looking for.
  EnvConfig expert_env = env_config;
  expert_env.stall_speed = -1.0;
  expert_env.stall_progress = -1.0;
  struct Job {
    std::shared_ptr<const fabrics::RobotModel<N>> model;
    const EnvConfig& cfg;
    const std::vector<fabrics::Problem>& pool;
    const DemoConfig& config;
    std::vector<Episode>& eps;
    std::vector<std::unique_ptr<FabricEnv<N>>> envs;
    void init(int w) {
      envs[static_cast<std::size_t>(w)] = std::make_unique<FabricEnv<N>>(model, cfg);
      envs[static_cast<std::size_t>(w)]->set_stage(2);
    }
    void operator()(int i, int w) {
      eps[static_cast<std::size_t>(i)] = demonstrate_one<N>(*model, *envs[static_cast<std::size_t>(w)], pool[static_cast<std::size_t>(i)], config);
    }
  } job{model, expert_env, pool, config, eps, std::vector<std::unique_ptr<FabricEnv<N>>>(static_cast<std::size_t>(std::max(threads, 1)))};
  parallel(n, threads, "demonstrations", job);
  Demonstrations d = gather(eps, FabricEnv<N>(model, expert_env));
  for (const Episode& e : eps) {
    d.direct += e.direct, d.planned += e.planned, d.plan_failures += e.plan_failed, d.kept += e.kept && !e.direct;
    d.kinds.push_back(e.direct ? 1 : e.kept ? 2 : 0);
    d.paths.push_back(e.path);
  }
  d.problems = n;
  d.settings = demo_settings(config, env_config);
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return d;
#endif
}

template <int N>
Demonstrations relabel(std::shared_ptr<const fabrics::RobotModel<N>> model, const EnvConfig& env_config,
                       const std::vector<fabrics::Problem>& pool, const Demonstrations& first, const DemoConfig& config,
                       const std::string& policy_path, const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>& actor,
                       int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = static_cast<int>(std::min(first.kinds.size(), pool.size()));
  if (first.paths.size() != first.kinds.size()) throw Error("relabel: the demonstrations hold no plans (made by an older trainer?)");
  std::vector<Episode> eps(static_cast<std::size_t>(n));
  struct Job {
    std::shared_ptr<const fabrics::RobotModel<N>> model;
    const EnvConfig& cfg;
    const std::vector<fabrics::Problem>& pool;
    const Demonstrations& first;
    const DemoConfig& config;
    const std::string& policy_path;
    const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>& actor;
    std::vector<Episode>& eps;
    std::vector<std::unique_ptr<FabricEnv<N>>> envs;
    std::vector<std::unique_ptr<ppo::Policy>> policies;
    void init(int w) {
      auto& env = envs[static_cast<std::size_t>(w)];
      env = std::make_unique<FabricEnv<N>>(model, cfg);
      env->set_stage(2);
      policies[static_cast<std::size_t>(w)] = std::make_unique<ppo::Policy>(actor(env->obs_dim(), env->act_dim()), policy_path);
    }
    void operator()(int i, int w) {
      const std::int64_t kind = first.kinds[static_cast<std::size_t>(i)];
      if (kind == 0) return;
      FabricEnv<N>& env = *envs[static_cast<std::size_t>(w)];
      ppo::Policy& policy = *policies[static_cast<std::size_t>(w)];
      const fabrics::Problem& problem = pool[static_cast<std::size_t>(i)];
      Episode& ep = eps[static_cast<std::size_t>(i)];
      const Eigen::Index A = env.act_dim();
      const Eigen::VectorXf on = switch_only(A, 1.0f), only_switch = on;
      Eigen::VectorXf a(A);
      const Eigen::VectorXf all = Eigen::VectorXf::Ones(A);
      std::vector<fabrics::Vec<N>> path;
      const std::vector<double>& flat = first.paths[static_cast<std::size_t>(i)];
      for (std::size_t k = 0; k + N <= flat.size(); k += N) path.push_back(Eigen::Map<const fabrics::Vec<N>>(flat.data() + k));
      std::optional<fabrics::PathFollower<N>> follower;  // a direct problem planned with plan_direct has one too
      if (!path.empty()) follower.emplace(path, config.lookahead);
      fabrics::KinematicsData<N> kin(*model);
      const int frame = model->frame_index(problem.goal.frame);
      Eigen::VectorXf obs = env.reset_to(problem);
      if (cfg.takeover) {
        // Until the policy first takes over, the arm is on pure fabrics' own route, whose states the
        // expert labelled already; from then on every state is labelled: on a problem pure fabrics
        // solves, "hand back" (the switch +1 alone); on a planned one, the stored plan's carrot from
        // where the arm is (every action, the switch −1) until the path's end, then "hand back".
        bool deviated = false;
        for (;;) {
          if (deviated) {
            bool end = true;
            const Eigen::VectorXf c = kind == 2 && follower ? carrot_from_here(*model, env, *follower, kin, frame, false, end) : on;
            ep.obs.push_back(obs), ep.act.push_back(end ? on : c), ep.w.push_back(end ? only_switch : all);
          }
          policy.act(obs, a);
          const ppo::StepResult r = env.step(a);
          if (rollout_over(env, r)) break;
          deviated = deviated || !env.switch_on();  // the policy drove this step
          obs = r.observation;
        }
        return;
      }
      for (;;) {
        if (follower) {  // the plan's carrot from where the policy brought the arm
          bool end = false;
          // On a direct problem the expert switches now, and its hand and joint actions are the plan's.
          ep.obs.push_back(obs), ep.act.push_back(carrot_from_here(*model, env, *follower, kin, frame, kind == 1, end));
          ep.w.push_back(end && kind == 2 ? only_switch : all);
        } else {  // pure fabrics solves it from the start
          ep.obs.push_back(obs), ep.act.push_back(on), ep.w.push_back(only_switch);
        }
        policy.act(obs, a);
        const ppo::StepResult r = env.step(a);
        if (env.switch_on() || r.terminated || r.truncated) break;  // after the switch the fabric drives
        obs = r.observation;
      }
    }
  } job{model, env_config, pool, first, config, policy_path, actor, eps,
        std::vector<std::unique_ptr<FabricEnv<N>>>(static_cast<std::size_t>(std::max(threads, 1))),
        std::vector<std::unique_ptr<ppo::Policy>>(static_cast<std::size_t>(std::max(threads, 1)))};
  parallel(n, threads, "relabel", job);
  Demonstrations d = gather(eps, FabricEnv<N>(model, env_config));
  d.problems = n;
  d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return d;
}

void Demonstrations::append_samples(const Demonstrations& o) {
  if (obs.size() && (o.obs.rows() != obs.rows() || o.actions.rows() != actions.rows()))
    throw Error("Demonstrations::append_samples: sizes differ");
  auto cat = [](Eigen::MatrixXf& a, const Eigen::MatrixXf& b) {
    Eigen::MatrixXf c(b.rows(), a.cols() + b.cols());
    c << a, b;
    a.swap(c);
  };
  if (obs.size() == 0) obs.resize(o.obs.rows(), 0), actions.resize(o.actions.rows(), 0), weights.resize(o.weights.rows(), 0);
  cat(obs, o.obs), cat(actions, o.actions), cat(weights, o.weights);
}

void Demonstrations::extend(const Demonstrations& o) {
  append_samples(o);
  problems += o.problems, direct += o.direct, planned += o.planned, plan_failures += o.plan_failures, kept += o.kept;
  seconds += o.seconds;
  kinds.insert(kinds.end(), o.kinds.begin(), o.kinds.end());
  paths.insert(paths.end(), o.paths.begin(), o.paths.end());
}

std::string demo_settings(const DemoConfig& c, const EnvConfig& env) {
  char b[160];
  std::snprintf(b, sizeof b, "problems=%d;planning_time=%g;lookahead=%g;plan_direct=%d", c.problems, c.planning_time, c.lookahead,
                c.plan_direct ? 1 : 0);
  std::string s = b;
  if (c.plans != 1) s += ";plans=" + std::to_string(c.plans);  // one plan: the settings of files made before the field
  // likewise; 2: the goal's IK solutions turned by whole turns nearest the start (plan_joint_path
  // since 2026-12-24), so a file of the first version's plans is refused
  if (c.plan_to_pose) s += ";plan_to_pose=2";
  if (c.fallback_plans) s += ";fallback_plans=1";
  if (env.takeover) {  // the takeover expert (files made without it keep their settings)
    std::snprintf(b, sizeof b, ";takeover=1;stuck_speed=%g;stuck_time=%g", c.stuck_speed, c.stuck_time);
    s += b;
  }
  return s;
}

void save_demonstrations(const std::string& path, const Demonstrations& d) {
  ppo::SafetensorsWriter w;
  w.metadata("format", "fabrics-demonstrations");
  w.metadata("samples", std::to_string(d.obs.cols()));
  w.metadata("obs_dim", std::to_string(d.obs.rows()));
  w.metadata("act_dim", std::to_string(d.actions.rows()));
  w.metadata("problems", std::to_string(d.problems));
  w.metadata("direct", std::to_string(d.direct));
  w.metadata("planned", std::to_string(d.planned));
  w.metadata("plan_failures", std::to_string(d.plan_failures));
  w.metadata("kept", std::to_string(d.kept));
  w.metadata("recorded_problems", std::to_string(d.kinds.size()));
  w.metadata("settings", d.settings);
  // Column-major (dim × n) is row-major (n × dim): one sample per row. Not copied (gigabytes):
  // write() streams them from d.
  w.add_view("obs", {d.obs.cols(), d.obs.rows()}, d.obs.data(), static_cast<std::size_t>(d.obs.size()));
  w.add_view("actions", {d.actions.cols(), d.actions.rows()}, d.actions.data(), static_cast<std::size_t>(d.actions.size()));
  w.add_view("weights", {d.weights.cols(), d.weights.rows()}, d.weights.data(), static_cast<std::size_t>(d.weights.size()));
  std::vector<double> flat;
  std::vector<std::int64_t> offsets{0};
  for (const auto& p : d.paths) flat.insert(flat.end(), p.begin(), p.end()), offsets.push_back(static_cast<std::int64_t>(flat.size()));
  if (!d.kinds.empty()) {
    w.add("kinds", {static_cast<std::int64_t>(d.kinds.size())}, d.kinds.data(), d.kinds.size());
    w.add("path_offsets", {static_cast<std::int64_t>(offsets.size())}, offsets.data(), offsets.size());
    w.add("paths", {static_cast<std::int64_t>(flat.size())}, flat.data(), flat.size());
  }
  w.write(path);
}

Demonstrations load_demonstrations(const std::string& path) {
  const ppo::SafetensorsFile f = ppo::SafetensorsFile::load(path);
  if (f.metadata("format") != "fabrics-demonstrations") throw Error("'" + path + "': not a demonstrations file (metadata format '" + f.metadata("format") + "')");
  auto count = [&](const char* key) {
    const std::string v = f.metadata(key);
    char* end = nullptr;
    const long long x = std::strtoll(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || x < 0) throw Error("'" + path + "': metadata '" + key + "' is not a count");
    return static_cast<Eigen::Index>(x);
  };
  const Eigen::Index n = count("samples"), D = count("obs_dim"), A = count("act_dim");
  Demonstrations d;
  d.obs.resize(D, n), d.actions.resize(A, n), d.weights.resize(A, n);
  f.read("obs", {n, D}, d.obs.data(), static_cast<std::size_t>(d.obs.size()));
  f.read("actions", {n, A}, d.actions.data(), static_cast<std::size_t>(d.actions.size()));
  f.read("weights", {n, A}, d.weights.data(), static_cast<std::size_t>(d.weights.size()));
  d.problems = static_cast<int>(count("problems")), d.direct = static_cast<int>(count("direct")), d.planned = static_cast<int>(count("planned"));
  d.plan_failures = static_cast<int>(count("plan_failures")), d.kept = static_cast<int>(count("kept"));
  d.settings = f.metadata("settings");
  const Eigen::Index np = f.metadata("recorded_problems").empty() ? 0 : count("recorded_problems");
  if (np > 0) {
    d.kinds.resize(static_cast<std::size_t>(np));
    f.read("kinds", {np}, d.kinds.data(), d.kinds.size());
    std::vector<std::int64_t> offsets(static_cast<std::size_t>(np + 1));
    f.read("path_offsets", {np + 1}, offsets.data(), offsets.size());
    for (std::size_t i = 0; i < offsets.size(); ++i)
      if (offsets[i] < 0 || (i > 0 && offsets[i] < offsets[i - 1])) throw Error("'" + path + "': tensor 'path_offsets' is not ascending");
    std::vector<double> flat(static_cast<std::size_t>(offsets.back()));
    f.read("paths", {offsets.back()}, flat.data(), flat.size());
    for (Eigen::Index i = 0; i < np; ++i)
      d.paths.emplace_back(flat.begin() + offsets[static_cast<std::size_t>(i)], flat.begin() + offsets[static_cast<std::size_t>(i) + 1]);
  }
  return d;
}

template Demonstrations relabel<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                   const Demonstrations&, const DemoConfig&, const std::string&,
                                   const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>&, int);
template Demonstrations relabel<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                   const Demonstrations&, const DemoConfig&, const std::string&,
                                   const std::function<std::unique_ptr<ppo::Layer<float>>(Eigen::Index, Eigen::Index)>&, int);
template Demonstrations demonstrate<6>(std::shared_ptr<const fabrics::RobotModel<6>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                       const DemoConfig&, int);
template Demonstrations demonstrate<7>(std::shared_ptr<const fabrics::RobotModel<7>>, const EnvConfig&, const std::vector<fabrics::Problem>&,
                                       const DemoConfig&, int);

}  // namespace trainer
