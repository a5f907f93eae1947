// trainer: geometric-fabrics-guided RL (thesis section 3.4) on a CPU. PPO (include/ppo) trains a
// policy that steers the fabric controller (include/fabrics) through FabricEnv.
//
//   trainer [--config FILE.json] [--out DIR] [--resume] [--steps N] [--envs N] [--threads N]
//           [--seed S] [--eval-problems FILE.json]... [--quiet] [--mpi]
//   mpirun -np K trainer …   (data-parallel: K ranks × `envs` environments; built with MPI)
//
// Writes into DIR: log.csv (one row per update), curve.svg (success vs steps), checkpoint.safetensors
// (+ trainer_state.json) every checkpoint_every updates, policy.safetensors (+ policy.safetensors.json)
// at every evaluation and at the end. All files are written atomically.
//
// Under an MPI launcher (detected from its environment variables, or forced with --mpi) every rank
// runs its own `envs` environments and PPO merges gradients and statistics over ranks (ppo/mpi.hpp);
// rank 0 alone prints progress and writes files; all ranks share the held-out evaluation. All ranks
// draw the same training pool; environments are numbered globally, so rank r's episodes differ from
// every other rank's.
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include <fabrics/io.hpp>
#include <ppo/ppo.hpp>

#include "config.hpp"
#include "demonstrations.hpp"
#include "../../tools/plots.hpp"

#ifdef FABRICS_TRAINER_MPI
#include <ppo/mpi.hpp>
#endif

namespace {

using trainer::Error;

struct Args {
  std::string config, out = "trainer_out";
  std::vector<std::string> eval_problems;
  bool resume = false, quiet = false, mpi = false;
  std::int64_t steps = -1;
  int envs = -1, threads = -1;
  long long seed = -1;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "trainer: %s\n"
               "usage: trainer [--config FILE.json] [--out DIR] [--resume] [--steps N] [--envs N] [--threads N]\n"
               "               [--seed S] [--eval-problems FILE.json]... [--quiet] [--mpi]\n"
               "  --eval-problems: repeatable; the files are evaluated together and replace the config's eval_problems.\n"
               "  Data-parallel: mpirun -np K trainer … (K ranks × envs environments; --mpi forces MPI on).\n"
               "  Every config field and its default: examples/trainer/config.hpp (README: \"The trainer\").\n",
               why.c_str());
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
    if (k == "--config") a.config = value();
    else if (k == "--out") a.out = value();
    else if (k == "--resume") a.resume = true;
    else if (k == "--quiet") a.quiet = true;
    else if (k == "--mpi") a.mpi = true;
    else if (k == "--steps") a.steps = std::atoll(value().c_str());
    else if (k == "--envs") a.envs = std::atoi(value().c_str());
    else if (k == "--threads") a.threads = std::atoi(value().c_str());
    else if (k == "--seed") a.seed = std::atoll(value().c_str());
    else if (k == "--eval-problems") a.eval_problems.push_back(value());
    else if (k == "--help" || k == "-h") usage("help");
    else usage("unknown option '" + k + "'");
  }
  return a;
}

// One row of log.csv.
struct Row {
  std::int64_t update = 0, env_steps = 0;
  double seconds = 0, steps_per_second = 0;
  int stage = 1;
  std::int64_t episodes = 0;
  double success = NAN, collision = NAN, switched = NAN, unique_cells = NAN, mean_return = NAN;
  double policy_loss = 0, value_loss = 0, entropy = 0, kl = 0, lr = 0;
  double eval_success = NAN, eval_collision = NAN;
};

const char* kHeader =
    "update,env_steps,seconds,steps_per_second,stage,episodes,success_rate,collision_rate,switch_rate,unique_cells,"
    "mean_return,policy_loss,value_loss,entropy,approx_kl,lr,eval_success,eval_collision";

std::string fmt(double x) {
  if (!std::isfinite(x)) return "";
  char b[48];
  std::snprintf(b, sizeof b, "%.6g", x);
  return b;
}

std::string to_csv(const Row& r) {
  return std::to_string(r.update) + "," + std::to_string(r.env_steps) + "," + fmt(r.seconds) + "," + fmt(r.steps_per_second) + "," +
         std::to_string(r.stage) + "," + std::to_string(r.episodes) + "," + fmt(r.success) + "," + fmt(r.collision) + "," +
         fmt(r.switched) + "," + fmt(r.unique_cells) + "," + fmt(r.mean_return) + "," + fmt(r.policy_loss) + "," +
         fmt(r.value_loss) + "," + fmt(r.entropy) + "," + fmt(r.kl) + "," + fmt(r.lr) + "," + fmt(r.eval_success) + "," +
         fmt(r.eval_collision);
}

std::string read_text(const std::string& path) { return fabrics::read_file(path); }

bool exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0;
}

// The training pool: problem i draws its family from the mix with its own stream, so the pool is
// the same for any thread count.
template <int N>
std::vector<fabrics::Problem> make_pool(const fabrics::RobotModel<N>& model, const trainer::TrainerConfig& c, const std::string& frame,
                                        const std::vector<fabrics::Problem>& dataset, int threads) {
  std::vector<std::pair<std::string, double>> mix(c.mix.begin(), c.mix.end());
  double total = 0;
  for (const auto& m : mix) total += m.second;
  if (!(total > 0)) throw Error("config: every 'mix' weight is 0");
  std::vector<fabrics::Problem> pool(c.pool_size);
  std::vector<std::string> errors(threads);
  std::atomic<int> next{0};
  auto worker = [&](int w) {
    try {
      for (int i; (i = next++) < c.pool_size;) {
        fabrics::SceneRng rng(ppo::derive_seed(c.seed, 0x5CE7E000ull + static_cast<std::uint64_t>(i)));
        double u = rng.uniform() * total;
        std::string family = mix.back().first;
        for (const auto& m : mix) {
          if (u < m.second) {
            family = m.first;
            break;
          }
          u -= m.second;
        }
        if (family == "dataset") {
          pool[i] = dataset[rng.next() % dataset.size()];
        } else {
          pool[i] = fabrics::family_problem(model, family, frame, ppo::derive_seed(c.seed, 0x900Dull), static_cast<std::uint64_t>(i),
                                            family + "-" + std::to_string(i));
        }
      }
    } catch (const std::exception& e) {
      errors[w] = e.what();
      next = c.pool_size;
    }
  };
  std::vector<std::thread> ts;
  for (int j = 1; j < threads; ++j) ts.emplace_back(worker, j);
  worker(0);
  for (auto& t : ts) t.join();
  for (const auto& e : errors)
    if (!e.empty()) throw Error("training pool: " + e);
  return pool;
}

template <int N>
int run(const fabrics::RobotModel<N>& robot, trainer::TrainerConfig cfg, Args a, std::shared_ptr<ppo::Collective> comm) {
  using namespace trainer;
  const bool root = comm->rank() == 0;
  if (!root) a.quiet = true;
  auto model = std::make_shared<const fabrics::RobotModel<N>>(robot);
  cfg.env.keypoints = fabrics::KeypointBox::for_robot(cfg.robot);
  const std::string frame = fabrics::robot_entry(cfg.robot).goal_frame;
  ::mkdir(a.out.c_str(), 0755);
  if (!exists(a.out)) throw Error("cannot create output directory '" + a.out + "'");
  const std::string ckpt = a.out + "/checkpoint.safetensors", state_path = a.out + "/trainer_state.json",
                    csv_path = a.out + "/log.csv", policy_path = a.out + "/policy.safetensors";

  std::vector<fabrics::Problem> dataset, held_out;
  for (const std::string& f : cfg.dataset) {
    fabrics::ProblemSet s = fabrics::load_problem_set(f);
    s.validate(*model);
    for (auto& p : s.problems) dataset.push_back(std::move(p));
  }
  for (const std::string& f : cfg.eval_problems) {
    fabrics::ProblemSet s = fabrics::load_problem_set(f);
    s.validate(*model);
    for (auto& p : s.problems) held_out.push_back(std::move(p));
  }
  const auto t_pool = std::chrono::steady_clock::now();
  auto pool = std::make_shared<const std::vector<fabrics::Problem>>(make_pool(*model, cfg, frame, dataset, cfg.threads));
  if (!a.quiet)
    std::fprintf(stderr, "trainer: %d training problems drawn in %.1f s\n", cfg.pool_size,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t_pool).count());

  std::vector<FabricEnv<N>> envs;
  envs.reserve(cfg.envs);
  for (int e = 0; e < cfg.envs; ++e) envs.emplace_back(model, cfg.env, pool);
  int stage = cfg.curriculum ? 1 : 2;
  for (auto& e : envs) e.set_stage(stage);
  const Eigen::Index D = envs[0].obs_dim(), A = envs[0].act_dim();
  ppo::ActorCritic<float> ac(make_actor(cfg.network, cfg.mlp_hidden, cfg.env, D, A), make_critic(cfg.network, cfg.mlp_hidden, cfg.env, D));
  ppo::PPO<FabricEnv<N>> algo(std::move(envs), std::move(ac), cfg.ppo, comm);
  if (cfg.switch_bias != 0.0) reset_switch_output(algo.model(), cfg.switch_bias);  // a resume overwrites it below
  if (!a.quiet && comm->size() > 1)
    std::fprintf(stderr, "trainer: %d ranks x %d environments (%lld in all)\n", comm->size(), cfg.envs,
                 static_cast<long long>(algo.global_envs()));

  std::vector<std::string> rows;
  double seconds0 = 0;
  if (a.resume) {
    if (!exists(ckpt)) throw Error("--resume: no checkpoint '" + ckpt + "'");
    algo.load_checkpoint(ckpt);
    const nlohmann::json st = nlohmann::json::parse(read_text(state_path));
    stage = st.at("stage").get<int>();
    seconds0 = st.at("seconds").get<double>();
    for (auto& e : algo.envs()) e.set_stage(stage);
    std::stringstream ss(read_text(csv_path));
    std::string line;
    std::getline(ss, line);  // header
    while (std::getline(ss, line))
      if (!line.empty() && std::atoll(line.c_str()) <= algo.updates()) rows.push_back(line);  // drop rows after the checkpoint
    if (!a.quiet) std::fprintf(stderr, "trainer: resumed at update %lld, %lld steps, stage %d\n", static_cast<long long>(algo.updates()),
                               static_cast<long long>(algo.env_steps()), stage);
  }
  const PolicyInfo info{cfg.robot, cfg.network, cfg.mlp_hidden, cfg.env};
  auto write_logs = [&] {
    if (!root) return;
    std::string text = std::string(kHeader) + "\n";
    for (const auto& r : rows) text += r + "\n";
    fabrics::write_file_atomic(csv_path, text);
    fabrics::write_file_atomic(a.out + "/curve.svg", plots::training_curve(text));
  };
  auto export_policy = [&] {
    if (!root) return;
    algo.export_policy(policy_path);
    save_policy_info(policy_path + ".json", info);
  };
  auto checkpoint = [&](double seconds) {
    algo.save_checkpoint(ckpt);  // collective
    if (root)
      fabrics::write_file_atomic(state_path, nlohmann::json{{"stage", stage}, {"seconds", seconds}, {"update", algo.updates()}}.dump() + "\n");
  };
  // The held-out evaluation is shared by all ranks: rank r rolls out problems r, r + K, r + 2K, … of
  // the first eval_limit (interleaved, so the sources' costs spread evenly) and the success and
  // collision counts are summed, so K ranks report exactly what one process would, K times sooner.
  // The policy file's bytes reach the other ranks by broadcast (no shared file system needed); each
  // writes them to its own file in --out and removes it after the rollouts.
  const int eval_count = cfg.eval_limit >= 0 ? std::min<int>(cfg.eval_limit, static_cast<int>(held_out.size()))
                                             : static_cast<int>(held_out.size());
  auto evaluate = [&](Row& r) {
    if (eval_count == 0) return;
    export_policy();
    const int K = comm->size(), rank = comm->rank();
    std::string path = policy_path;
    if (K > 1) {
      std::string bytes = root ? read_text(policy_path) : std::string();
      std::uint64_t len = bytes.size();
      comm->broadcast(&len, sizeof len, 0);
      bytes.resize(len);
      comm->broadcast(bytes.data(), len, 0);
      if (!root) {
        path = a.out + "/.eval_policy.rank" + std::to_string(rank) + ".safetensors";
        fabrics::write_file_atomic(path, bytes);
      }
    }
    std::vector<fabrics::Problem> share;
    for (int i = rank; i < eval_count; i += K) share.push_back(held_out[static_cast<std::size_t>(i)]);
    const auto res = evaluate_policy<N>(model, info, path, share, -1, cfg.threads);
    if (!root) std::remove(path.c_str());
    const fabrics::EvalSummary s = fabrics::summarize(res);  // the share's rates, as counts below
    const double n = static_cast<double>(s.problems);
    double x[2] = {std::round(s.success_keypoint * n), std::round(s.collision * n)};
    if (K > 1) comm->allreduce_sum(x, 2);
    r.eval_success = x[0] / eval_count;
    r.eval_collision = x[1] / eval_count;
  };

  // Warm start: behaviour cloning from planner demonstrations (issue 24), then PPO in stage 2.
  if (cfg.demos.problems > 0 && !a.resume) {
    if (comm->size() > 1 && cfg.demos.dagger_rounds > 0)
      throw Error("demonstrations: DAgger rounds run in one process (clone there, then fine-tune on K ranks with --resume)");
    auto check_dims = [&](const Demonstrations& x, const std::string& file) {
      if (x.obs.rows() != D || x.actions.rows() != A)
        throw Error("'" + file + "': demonstrations of obs/act dims " + std::to_string(x.obs.rows()) + "/" +
                    std::to_string(x.actions.rows()) + ", this environment has " + std::to_string(D) + "/" + std::to_string(A));
    };
    Demonstrations d;
    if (!cfg.demo_file.empty() && exists(cfg.demo_file)) {
      d = load_demonstrations(cfg.demo_file);
      if (d.settings != demo_settings(cfg.demos, cfg.env))
        throw Error("'" + cfg.demo_file + "': demonstrations made with '" + d.settings + "', the config asks for '" +
                    demo_settings(cfg.demos, cfg.env) + "' (remove the file or name another in demonstrations.file)");
      check_dims(d, cfg.demo_file);
    } else {
      if (comm->size() > 1)
        throw Error("demonstrations: a data-parallel run needs 'demonstrations.file' made beforehand by one process (the plans depend on timing)");
      int first = 0;  // problems already demonstrated in demonstrations.extends
      if (!cfg.demo_extends.empty() && exists(cfg.demo_extends)) {
        d = load_demonstrations(cfg.demo_extends);
        DemoConfig same = cfg.demos;
        same.problems = d.problems;
        if (d.problems >= cfg.demos.problems || d.settings != demo_settings(same, cfg.env) || d.kinds.size() != static_cast<std::size_t>(d.problems))
          throw Error("'" + cfg.demo_extends + "' (demonstrations.extends): demonstrations made with '" + d.settings +
                      "'; extending needs those of fewer than " + std::to_string(cfg.demos.problems) + " problems with the settings '" +
                      demo_settings(same, cfg.env) + "'");
        check_dims(d, cfg.demo_extends);
        first = d.problems;
        if (!a.quiet) std::fprintf(stderr, "trainer: extending the demonstrations of %d problems in '%s'\n", first, cfg.demo_extends.c_str());
      }
      const std::size_t end = std::min(pool->size(), static_cast<std::size_t>(cfg.demos.problems));
      const std::vector<fabrics::Problem> rest(pool->begin() + std::min<std::size_t>(first, end), pool->begin() + end);
      DemoConfig rc = cfg.demos;
      rc.problems = static_cast<int>(rest.size());
      Demonstrations more = demonstrate<N>(model, cfg.env, rest, rc, cfg.threads);
      if (first == 0) {
        d = std::move(more);
      } else {
        d.extend(more);
        more = Demonstrations();
      }
      d.settings = demo_settings(cfg.demos, cfg.env);
      if (!cfg.demo_file.empty()) save_demonstrations(cfg.demo_file, d);
    }
    if (!a.quiet)
      std::fprintf(stderr, "trainer: demonstrations of %d problems: %d direct (pure fabrics), %d planned, %d plans not found, %d kept; %lld samples in %.0f s\n",
                   d.problems, d.direct, d.planned, d.plan_failures, d.kept, static_cast<long long>(d.obs.cols()), d.seconds);
    // Round 0 clones the expert's own rollouts; each DAgger round adds the expert's labels of the
    // states the cloned policy visits and clones again (from the current weights).
    const std::string clone_path = a.out + "/policy_clone.safetensors";
    auto export_clone = [&](const std::string& path) {  // the export and its description
      algo.export_policy(path);
      save_policy_info(path + ".json", info);
    };
    std::string text = "round,epoch,samples,train_loss,validation_loss,seconds\n", rounds = "round,samples,eval_success,eval_collision\n";
    Row r;
    r.stage = 2;
    for (int round = 0; round <= cfg.demos.dagger_rounds; ++round) {
      const auto tc = std::chrono::steady_clock::now();
      if (round > 0) {
        const Demonstrations more = relabel<N>(model, cfg.env, *pool, d, cfg.demos, clone_path,
                                               [&](Eigen::Index obs_dim, Eigen::Index act_dim) {
                                                 return make_actor(cfg.network, cfg.mlp_hidden, cfg.env, obs_dim, act_dim);
                                               }, cfg.threads);
        d.append_samples(more);
        if (!a.quiet) std::fprintf(stderr, "trainer: DAgger round %d: %lld states relabelled in %.0f s\n", round, static_cast<long long>(more.obs.cols()), more.seconds);
      }
      ppo::CloneConfig cc = cfg.clone;
      if (round > 0) cc.validation_fraction = 0;  // the held-back problems of round 0 are relabelled too
      const ppo::CloneStats cs = algo.clone(d.obs, d.actions, d.weights, cc);
      const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
      for (std::size_t e = 0; e < cs.train_loss.size(); ++e)
        text += std::to_string(round) + "," + std::to_string(e + 1) + "," + std::to_string(d.obs.cols()) + "," + fmt(cs.train_loss[e]) + "," +
                (e < cs.validation_loss.size() ? fmt(cs.validation_loss[e]) : "") + "," + fmt(secs) + "\n";
      if (root) {
        fabrics::write_file_atomic(a.out + "/clone.csv", text);
        export_clone(clone_path);
        if (round < cfg.demos.dagger_rounds)  // the rounds before the last stay, to be compared
          export_clone(a.out + "/policy_clone_round" + std::to_string(round) + ".safetensors");
      }
      if (!a.quiet)
        std::fprintf(stderr, "trainer: round %d cloned on %lld samples in %.0f s: loss %.4f (validation %s) after %d epochs\n", round,
                     static_cast<long long>(d.obs.cols()), secs, cs.train_loss.back(),
                     cs.validation_loss.empty() ? "-" : fmt(cs.validation_loss.back()).c_str(), cc.epochs);
      if (round < cfg.demos.dagger_rounds || eval_count > 0) {
        evaluate(r);
        rounds += std::to_string(round) + "," + std::to_string(d.obs.cols()) + "," + fmt(r.eval_success) + "," + fmt(r.eval_collision) + "\n";
        if (root) fabrics::write_file_atomic(a.out + "/clone_rounds.csv", rounds);
        if (!a.quiet && !std::isnan(r.eval_success))
          std::fprintf(stderr, "trainer: cloned policy (round %d): held-out success %.1f%%, collisions %.1f%%\n", round, 100 * r.eval_success,
                       100 * r.eval_collision);
      }
    }
    if (root) {  // the last round's clone stays beside the fine-tuned policy
      export_clone(clone_path);
    }
    stage = 2;
    for (auto& e : algo.envs()) e.set_stage(2);
    if (cfg.critic_warmup_updates > 0) algo.set_actor_frozen(true);
    r.seconds = 0;
    rows.push_back(to_csv(r));
    write_logs();
  }
  if (a.resume && cfg.demos.problems > 0 && algo.updates() < cfg.critic_warmup_updates) algo.set_actor_frozen(true);

  const std::int64_t per_update = static_cast<std::int64_t>(algo.global_envs()) * cfg.ppo.horizon;
  const std::int64_t planned = (cfg.total_steps + per_update - 1) / per_update;
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return seconds0 + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  while (algo.env_steps() < cfg.total_steps) {
    const ppo::UpdateStats u = algo.update(planned);
    if (algo.actor_frozen() && u.update >= cfg.critic_warmup_updates) algo.set_actor_frozen(false);  // the critic has warmed up
    EpisodeStats es;
    for (auto& e : algo.envs()) es.merge(e.take_stats());
    if (comm->size() > 1) {  // all ranks' episodes: the curriculum switches everywhere at once
      double x[5] = {static_cast<double>(es.episodes), static_cast<double>(es.successes), static_cast<double>(es.collisions),
                     static_cast<double>(es.switched), es.unique_cells};
      comm->allreduce_sum(x, 5);
      es.episodes = static_cast<std::int64_t>(x[0]), es.successes = static_cast<std::int64_t>(x[1]);
      es.collisions = static_cast<std::int64_t>(x[2]), es.switched = static_cast<std::int64_t>(x[3]), es.unique_cells = x[4];
    }
    Row r;
    r.update = u.update, r.env_steps = u.env_steps, r.steps_per_second = u.steps_per_second, r.stage = stage;
    r.episodes = es.episodes, r.mean_return = u.mean_return;
    if (es.episodes > 0) {
      const double n = static_cast<double>(es.episodes);
      r.success = es.successes / n, r.collision = es.collisions / n, r.switched = es.switched / n, r.unique_cells = es.unique_cells / n;
    }
    r.policy_loss = u.policy_loss, r.value_loss = u.value_loss, r.entropy = u.entropy, r.kl = u.approx_kl, r.lr = u.lr;
    if (stage == 1 && ((es.episodes > 0 && r.unique_cells >= cfg.curriculum_threshold) ||
                       (cfg.curriculum_max_steps > 0 && u.env_steps >= cfg.curriculum_max_steps))) {
      stage = 2;
      for (auto& e : algo.envs()) e.set_stage(2);
      if (cfg.switch_bias != 0.0) reset_switch_output(algo.model(), cfg.switch_bias);  // stage 2 starts from pure fabrics
      if (!a.quiet) std::fprintf(stderr, "\ntrainer: curriculum stage 2 at update %lld (%.1f unique cells per episode)\n",
                                 static_cast<long long>(u.update), r.unique_cells);
    }
    const bool last = algo.env_steps() >= cfg.total_steps;
    if (last || (cfg.eval_every > 0 && u.update % cfg.eval_every == 0)) evaluate(r);
    r.seconds = elapsed();
    rows.push_back(to_csv(r));
    write_logs();
    if (last || (cfg.checkpoint_every > 0 && u.update % cfg.checkpoint_every == 0)) checkpoint(r.seconds);
    if (!a.quiet) {
      std::fprintf(stderr, "\rupdate %lld  steps %lld/%lld  %.0f steps/s  stage %d  success %.0f%%  collision %.0f%%  return %.1f  cells %.1f%s",
                   static_cast<long long>(u.update), static_cast<long long>(u.env_steps), static_cast<long long>(cfg.total_steps),
                   u.steps_per_second, r.stage, 100 * (std::isnan(r.success) ? 0 : r.success),
                   100 * (std::isnan(r.collision) ? 0 : r.collision), std::isnan(r.mean_return) ? 0.0 : r.mean_return,
                   std::isnan(r.unique_cells) ? 0.0 : r.unique_cells,
                   std::isnan(r.eval_success) ? "" : ("  eval " + fmt(100 * r.eval_success) + "%").c_str());
      if (!std::isnan(r.eval_success)) std::fprintf(stderr, "\n");
    }
  }
  export_policy();
  if (!a.quiet) std::fprintf(stderr, "\n");
  if (root)
    std::printf("trainer: %lld steps in %.0f s; policy %s; log %s\n", static_cast<long long>(algo.env_steps()), elapsed(),
                policy_path.c_str(), csv_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::shared_ptr<ppo::Collective> comm = std::make_shared<ppo::SingleProcess>();
#ifdef FABRICS_TRAINER_MPI
  std::unique_ptr<ppo::MpiSession> mpi;
  if (a.mpi || ppo::MpiSession::launched()) {
    try {
      mpi = std::make_unique<ppo::MpiSession>(argc, argv);
      comm = std::make_shared<ppo::MpiCollective>();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "trainer: %s\n", e.what());
      return 1;
    }
  }
#else
  if (a.mpi) {
    std::fprintf(stderr, "trainer: --mpi: this trainer was built without MPI (install libopenmpi-dev and rebuild)\n");
    return 2;
  }
#endif
  try {
    trainer::TrainerConfig cfg = a.config.empty() ? trainer::config_from_json("{}", "defaults") : trainer::load_config(a.config);
    if (a.steps > 0) cfg.total_steps = a.steps;
    if (a.envs > 0) cfg.envs = a.envs;
    if (a.threads > 0) cfg.threads = cfg.ppo.threads = a.threads;
    if (a.seed >= 0) cfg.seed = cfg.ppo.seed = static_cast<std::uint64_t>(a.seed);
    if (!a.eval_problems.empty()) cfg.eval_problems = a.eval_problems;
    return fabrics::with_robot(cfg.robot, [&](const auto& model) { return run(model, cfg, a, comm); });
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\ntrainer%s: %s\n", comm->size() > 1 ? (" (rank " + std::to_string(comm->rank()) + ")").c_str() : "",
                 e.what());
#ifdef FABRICS_TRAINER_MPI
    if (comm->size() > 1) MPI_Abort(MPI_COMM_WORLD, 1);  // the other ranks would wait in a collective
#endif
    return 1;
  }
}
