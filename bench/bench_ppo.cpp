// ppo benchmarks: (a) wall time of the Pendulum training of the learning test (300k steps),
// (b) forward and forward+backward throughput of the thesis's actor network (batch 256 and 4096,
// 1 and 2 threads), with the fraction of the measured fp32 FMA peak of one core.
#include <benchmark/benchmark.h>

#include "isa.hpp"

#include <ppo/envs/pendulum.hpp>
#include <ppo/ppo.hpp>

#include <chrono>
#include <memory>
#include <vector>

namespace {

using namespace ppo;

// The learning test's configuration (test/test_ppo_algo.cpp).
void BM_PendulumTrain300k(benchmark::State& state) {
  double ret = 0, seconds = 0;
  for (auto _ : state) {
    PPOConfig c;
    c.horizon = 1024, c.epochs = 2, c.minibatch_size = 256, c.gamma = 0.95, c.lr = 1e-3;
    c.schedule = LrSchedule::kConstant, c.max_grad_norm = 0.5, c.seed = 1;
    PPO<envs::Pendulum> ppo(std::vector<envs::Pendulum>(4),
                            ActorCritic<float>(mlp<float>(3, {64, 64}, 1, Activation::kTanh, 0.01),
                                               mlp<float>(3, {64, 64}, 1, Activation::kTanh, 1.0)),
                            c);
    const auto t0 = std::chrono::steady_clock::now();
    ppo.train(300000);
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.PauseTiming();
    ret = envs::evaluate_pendulum([&](const Eigen::VectorXf& o) { return ppo.act_deterministic(o); }, 100, 2024);
    state.ResumeTiming();
  }
  state.counters["train_s"] = seconds;
  state.counters["eval_return"] = ret;
}
BENCHMARK(BM_PendulumTrain300k)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Thesis observation: BPS 16³×3, exploration map 20³, 100 proprioceptive features; 14 actions
// (EE translation 3 + axis-angle 3 + joint target 7 + switch 1).
ThesisInputs thesis_inputs() {
  ThesisInputs in;
  in.proprio = 100;
  return in;
}

struct NetFixture {
  Network<float> net{"actor", thesis_network<float>(thesis_inputs(), 14, 0.01)};
  Eigen::VectorXf p, g;
  Eigen::MatrixXf x, dy;
  std::vector<Workspace<float>> ws;
  NetFixture(Index batch, int threads) {
    Rng rng(1);
    p.resize(net.num_params());
    g.setZero(net.num_params());
    net.init(p.data(), rng);
    x = Eigen::MatrixXf::Random(net.in_dim(), batch);
    dy = Eigen::MatrixXf::Random(net.out_dim(), batch);
    ws.resize(threads);
    for (auto& w : ws) net.reserve(w, (batch + threads - 1) / threads);
  }
};

void run_net(benchmark::State& state, bool backward) {
  const Index batch = state.range(0);
  const int threads = static_cast<int>(state.range(1));
  NetFixture f(batch, threads);
  ThreadPool pool(threads);
  const Index part = (batch + threads - 1) / threads;
  std::vector<Eigen::VectorXf> grads(threads, Eigen::VectorXf::Zero(f.net.num_params()));
  for (auto _ : state) {
    pool.run(threads, [&](std::int64_t t, int) {
      const Index b = t * part, n = std::min(part, batch - b);
      auto y = f.net.forward(f.p.data(), f.ws[t], f.x.middleCols(b, n));
      benchmark::DoNotOptimize(y.data());
      if (backward) f.net.backward(f.p.data(), f.ws[t], f.x.middleCols(b, n), f.dy.middleCols(b, n), grads[t].data());
    });
  }
  const double flops = f.net.root().flops();
  state.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(batch), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["MFLOP_per_sample_fwd"] = flops / 1e6;
  // Forward+backward: the backward pass costs about twice the forward (weight and input gradients).
  state.counters["GFLOP_per_s"] =
      benchmark::Counter(static_cast<double>(batch) * flops * (backward ? 3.0 : 1.0) / 1e9,
                         benchmark::Counter::kIsIterationInvariantRate);
}
void BM_ThesisActorForward(benchmark::State& state) { run_net(state, false); }
void BM_ThesisActorForwardBackward(benchmark::State& state) { run_net(state, true); }
BENCHMARK(BM_ThesisActorForward)->ArgsProduct({{256, 4096}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ThesisActorForwardBackward)->ArgsProduct({{256, 4096}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();

// One-sample policy inference (deployment): reaction-time component of the trainer issue.
void BM_ThesisActorSingle(benchmark::State& state) {
  NetFixture f(1, 1);
  for (auto _ : state) {
    auto y = f.net.forward(f.p.data(), f.ws[0], f.x);
    benchmark::DoNotOptimize(y.data());
  }
}
BENCHMARK(BM_ThesisActorSingle)->Unit(benchmark::kMicrosecond);

// Measured fp32 peak of one core for the instruction set this binary was compiled for:
// independent multiply-add chains on that instruction set's widest vectors.
void BM_Fp32PeakOneCore(benchmark::State& state) {
  // The vector width and the number of independent accumulators follow the instruction set this
  // binary was built for, so the kernel fits the register file it runs on (AVX-512: 16 of 32 zmm;
  // AVX/AVX2: 12 of 16 ymm; SSE: 12 of 16 xmm) and covers the multiply-add latency: the peak of
  // the ISA in the "isa" line, not of AVX-512 everywhere.
#if defined(__AVX512F__)
  constexpr int kBytes = 64, kAcc = 16;
#elif defined(__AVX__)
  constexpr int kBytes = 32, kAcc = 12;
#else
  constexpr int kBytes = 16, kAcc = 12;
#endif
  constexpr int kLanes = kBytes / 4;
  typedef float vf __attribute__((vector_size(kBytes)));
  vf acc[kAcc];
  for (int i = 0; i < kAcc; ++i)
    for (int j = 0; j < kLanes; ++j) acc[i][j] = 1.0f + 1e-3f * (i + j);
  vf a, b;
  for (int j = 0; j < kLanes; ++j) a[j] = 0.999999f, b[j] = 1e-7f;
  const int reps = 1 << 16;
  for (auto _ : state) {
    for (int r = 0; r < reps; ++r)
      for (int i = 0; i < kAcc; ++i) acc[i] = acc[i] * a + b;
    benchmark::DoNotOptimize(acc);
  }
  state.counters["lanes"] = kLanes;
  state.counters["GFLOP_per_s"] = benchmark::Counter(2.0 * kAcc * kLanes * reps / 1e9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Fp32PeakOneCore)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
