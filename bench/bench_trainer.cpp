// The example trainer's costs (Release): one environment policy step (30 fabric steps + collision
// checks, ideal tracking and with the simulator), the static BPS, the reaction time of a deployed
// policy (inference + BPS update, one core) for the MLP and the thesis's 3D-CNN, and whole PPO
// updates (rollout + learning) in policy steps per second on 1 and 2 threads.
#include <benchmark/benchmark.h>

#include "fabric_kernels.hpp"
#include "isa.hpp"

#include <fabrics/robots/robots.hpp>
#include <fabrics/sim/scenes.hpp>

#include "../examples/trainer/config.hpp"

namespace {

using trainer::EnvConfig;
using trainer::FabricEnv;

std::shared_ptr<const fabrics::RobotModel<7>> panda() {
  static const auto m = std::make_shared<const fabrics::RobotModel<7>>(fabrics::robots::panda());
  return m;
}

const std::vector<fabrics::Problem>& problems() {
  static const std::vector<fabrics::Problem> p = [] {
    std::vector<fabrics::Problem> v;
    for (int i = 0; i < 16; ++i) v.push_back(fabrics::family_problem(*panda(), "wall", "panda_hand", 3, i, "w"));
    for (int i = 0; i < 16; ++i) v.push_back(fabrics::family_problem(*panda(), "shelves", "panda_hand", 3, i, "s"));
    return v;
  }();
  return p;
}

EnvConfig config(bool coarse) {
  EnvConfig c;
  c.keypoints = fabrics::KeypointBox::panda_hand();
  if (coarse) c.bps.resolution = 8, c.explore.resolution = 10;  // the wall demonstration's MLP grids
  return c;
}

// One policy step with random actions, episodes restarted over the problems.
void BM_EnvPolicyStep(benchmark::State& st) {
  EnvConfig c = config(true);
  c.dynamics = st.range(0) != 0;
  auto pool = std::make_shared<const std::vector<fabrics::Problem>>(problems());
  FabricEnv<7> env(panda(), c, pool);
  env.set_stage(2);
  ppo::Rng rng(5);
  Eigen::VectorXf a(env.act_dim());
  std::uint64_t episode = 0;
  env.reset(episode++);
  for (auto _ : st) {
    for (Eigen::Index i = 0; i < a.size(); ++i) a[i] = static_cast<float>(0.5 * rng.normal());
    const ppo::StepResult r = env.step(a);
    if (r.terminated || r.truncated) {
      st.PauseTiming();
      env.reset(episode++);
      st.ResumeTiming();
    }
    benchmark::DoNotOptimize(r.reward);
  }
  st.counters["policy_steps/s"] = benchmark::Counter(static_cast<double>(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EnvPolicyStep)->ArgName("dynamics")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

// The static BPS of a shelf scene (16³ thesis grid), once per episode (per policy step when obstacles move).
void BM_StaticBps(benchmark::State& st) {
  const trainer::Grid g = config(st.range(0) == 8).bps;
  const fabrics::World& w = problems()[16].world;
  std::vector<float> out(3 * g.size());
  for (auto _ : st) {
    trainer::basis_point_set(w, g, 1.0, out.data());
    benchmark::ClobberMemory();
  }
  st.counters["obstacles"] = w.size();
}
BENCHMARK(BM_StaticBps)->ArgName("resolution")->Arg(16)->Arg(8)->Unit(benchmark::kMicrosecond);

// Reaction time of a deployed policy: one inference (observation normalisation + actor) plus the BPS
// update of a moving scene, single thread. Arg: 0 MLP on the demonstration's grids, 1 the thesis's 3D-CNN.
void BM_ReactionTime(benchmark::State& st) {
  const bool cnn = st.range(0) != 0;
  const EnvConfig c = config(!cnn);
  FabricEnv<7> env(panda(), c);
  const Eigen::Index D = env.obs_dim(), A = env.act_dim();
  const trainer::NetworkKind kind = cnn ? trainer::NetworkKind::kCnn : trainer::NetworkKind::kMlp;
  ppo::ActorCritic<float> ac(trainer::make_actor(kind, {256, 128}, c, D, A), trainer::make_critic(kind, {256, 128}, c, D));
  std::vector<FabricEnv<7>> envs;
  envs.emplace_back(panda(), c, std::make_shared<const std::vector<fabrics::Problem>>(problems()));
  ppo::PPOConfig pc;
  pc.horizon = 1;
  ppo::PPO<FabricEnv<7>> algo(std::move(envs), std::move(ac), pc);
  const std::string path = "/tmp/fabrics_bench_policy.safetensors";
  algo.export_policy(path);
  ppo::Policy policy(trainer::make_actor(kind, {256, 128}, c, D, A), path);
  Eigen::VectorXf obs = env.reset_to(problems()[16]), action(A);
  const fabrics::World& w = problems()[16].world;
  std::vector<float> bps(3 * c.bps.size());
  for (auto _ : st) {
    trainer::basis_point_set(w, c.bps, c.bps_cap, bps.data());
    policy.act(obs, action);
    benchmark::DoNotOptimize(action.data());
  }
}
BENCHMARK(BM_ReactionTime)->ArgName("cnn")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Whole PPO updates of the wall demonstration's configuration (32 envs × 32 steps, 4 epochs of
// minibatches of 256): policy steps per second with the network update included.
void BM_TrainUpdate(benchmark::State& st) {
  const EnvConfig c = config(true);
  EnvConfig cw = c;
  cw.joint_action = false;
  cw.switch_deadline = 0.25;
  auto pool = std::make_shared<const std::vector<fabrics::Problem>>(problems());
  std::vector<FabricEnv<7>> envs;
  for (int e = 0; e < 32; ++e) envs.emplace_back(panda(), cw, pool);
  for (auto& e : envs) e.set_stage(2);
  const Eigen::Index D = envs[0].obs_dim(), A = envs[0].act_dim();
  ppo::PPOConfig pc;
  pc.horizon = 32, pc.epochs = 4, pc.minibatch_size = 256, pc.threads = static_cast<int>(st.range(0)), pc.log_std_init = -0.5;
  ppo::ActorCritic<float> ac(trainer::make_actor(trainer::NetworkKind::kMlp, {256, 128}, cw, D, A),
                             trainer::make_critic(trainer::NetworkKind::kMlp, {256, 128}, cw, D));
  ppo::PPO<FabricEnv<7>> algo(std::move(envs), std::move(ac), pc);
  std::int64_t steps = 0;
  for (auto _ : st) {
    const ppo::UpdateStats u = algo.update();
    steps += 32 * 32;
    benchmark::DoNotOptimize(u.policy_loss);
  }
  st.counters["policy_steps/s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_TrainUpdate)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(4);

}  // namespace

BENCHMARK_MAIN();
