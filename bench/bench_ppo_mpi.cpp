// Data-parallel PPO over MPI: the thesis's network update (3D-CNN + MLP actor and critic, BPS 16³×3,
// exploration map 20³, 100 proprioceptive features, 14 actions) on K ranks.
//
//   mpirun -np 1 bench_ppo_mpi        # one rank
//   mpirun -np 2 bench_ppo_mpi        # two ranks (each its own envs and minibatches)
//
// Every rank runs a fixed number of iterations (collectives must match); rank 0 reports.
// samples/s counts the samples of all ranks that pass through the learning phase (epochs × rollout)
// per second of it; the environment is a cheap synthetic one, so the figure is the network update's.
#include <benchmark/benchmark.h>

#include "isa.hpp"

#include <ppo/mpi.hpp>
#include <ppo/ppo.hpp>

#include <memory>
#include <vector>

namespace {

using namespace ppo;

ThesisInputs thesis_inputs() {
  ThesisInputs in;
  in.proprio = 100;
  return in;
}

// Observations of the thesis's width drawn from the episode's generator; 50-step episodes.
struct SyntheticEnv {
  Index dim = thesis_inputs().size();
  Rng rng{0};
  int t = 0;
  Index obs_dim() const { return dim; }
  Index act_dim() const { return 14; }
  Eigen::VectorXf observe() {
    Eigen::VectorXf o(dim);
    for (Index i = 0; i < dim; ++i) o(i) = static_cast<float>(rng.uniform(-1.0, 1.0));
    return o;
  }
  Eigen::VectorXf reset(std::uint64_t seed) {
    rng.reseed(seed), t = 0;
    return observe();
  }
  StepResult step(const Eigen::VectorXf& a) {
    StepResult r;
    r.observation = observe();
    r.reward = -a.squaredNorm() * 0.01f;
    r.truncated = ++t >= 50;
    return r;
  }
};

std::shared_ptr<MpiCollective> g_comm;

void BM_ThesisUpdate(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  PPOConfig c;
  c.horizon = 16, c.epochs = 2, c.minibatch_size = 128, c.shard_size = 64, c.threads = threads, c.seed = 3;
  const Index envs = 16;
  ActorCritic<float> ac(thesis_network<float>(thesis_inputs(), 14, 0.01), thesis_network<float>(thesis_inputs(), 1, 1.0));
  PPO<SyntheticEnv> algo(std::vector<SyntheticEnv>(envs), std::move(ac), c, g_comm);
  double learn = 0;
  for (auto _ : st) {
    const UpdateStats u = algo.update();
    learn += u.learn_seconds;
    benchmark::DoNotOptimize(u.policy_loss);
  }
  const double samples = static_cast<double>(algo.global_envs() * c.horizon * c.epochs) * static_cast<double>(st.iterations());
  st.counters["ranks"] = g_comm->size();
  st.counters["params"] = static_cast<double>(algo.model().params().size());
  st.counters["learn_samples_per_s"] = samples / learn;
}
BENCHMARK(BM_ThesisUpdate)->ArgName("threads")->Arg(1)->Arg(2)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

// Reports nothing (ranks other than 0).
class Silent : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context&) override { return true; }
  void ReportRuns(const std::vector<Run>&) override {}
};

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  g_comm = std::make_shared<MpiCollective>();
  benchmark::Initialize(&argc, argv);
  if (g_comm->rank() == 0) {
    benchmark::RunSpecifiedBenchmarks();
  } else {
    Silent silent;
    benchmark::RunSpecifiedBenchmarks(&silent);
  }
  benchmark::Shutdown();
  g_comm.reset();
  return 0;
}
