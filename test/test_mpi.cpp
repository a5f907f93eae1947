// Data-parallel PPO over MPI, run by ctest as `mpirun -np 2` on loopback (test/CMakeLists.txt):
// the normaliser merge equals one pass over the concatenated data; after updates every rank holds
// bit-identical parameters; one update of K ranks × E environments equals, to float tolerance, one
// single-process update on the same K·E environments; a collective checkpoint resumes exactly.
// Assertions are CHECKs, so every rank runs the same collectives even when one of them fails.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <ppo/envs/pendulum.hpp>
#include <ppo/mpi.hpp>
#include <ppo/ppo.hpp>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

using namespace ppo;

namespace {

std::shared_ptr<MpiCollective> world() { return std::make_shared<MpiCollective>(); }

PPOConfig config(Index minibatch) {
  PPOConfig c;
  c.horizon = 32;
  c.epochs = 3;
  c.minibatch_size = minibatch;
  c.shard_size = 32;
  c.seed = 11;
  c.scale_rewards = true;  // every merged statistic in play: observations, values, returns
  return c;
}

ActorCritic<float> network() {
  return ActorCritic<float>(mlp<float>(3, {16, 16}, 1, Activation::kTanh, 0.01), mlp<float>(3, {16, 16}, 1, Activation::kTanh, 1.0));
}

PPO<envs::Pendulum> trainer(Index envs, Index minibatch, std::shared_ptr<Collective> comm) {
  return PPO<envs::Pendulum>(std::vector<envs::Pendulum>(envs), network(), config(minibatch), std::move(comm));
}

// Every rank's parameters, rank after rank (float bits in 64-bit words).
std::vector<std::uint64_t> gather_params(const Eigen::VectorXf& p, Collective& comm) {
  std::vector<std::uint64_t> bits(static_cast<std::size_t>(p.size()));
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    std::uint32_t b;
    std::memcpy(&b, p.data() + i, 4);
    bits[static_cast<std::size_t>(i)] = b;
  }
  return comm.allgather(bits);
}

}  // namespace

TEST_CASE("MPI: the normaliser merge equals one pass over all ranks' data", "[ppo][mpi]") {
  auto comm = world();
  const int K = comm->size(), r = comm->rank();
  // All ranks draw the same data; rank q owns 5 + 3q columns of it (unequal shares).
  Rng rng(3);
  std::vector<Eigen::MatrixXd> parts;
  for (int q = 0; q < K; ++q) {
    Eigen::MatrixXd x(4, 5 + 3 * q);
    for (Eigen::Index i = 0; i < x.size(); ++i) x(i) = 2.0 + 3.0 * rng.normal() + q;
    parts.push_back(x);
  }
  Eigen::MatrixXd prior(4, 7), all(4, 0);
  for (Eigen::Index i = 0; i < prior.size(); ++i) prior(i) = rng.normal();
  for (const auto& x : parts) {
    Eigen::MatrixXd grown(4, all.cols() + x.cols());
    grown << all, x;
    all = grown;
  }
  RunningMeanStd merged(4), single(4);
  merged.update(prior), single.update(prior);
  update_global(merged, parts[static_cast<std::size_t>(r)], *comm);
  single.update(all);
  CHECK(merged.count() == single.count());
  for (int i = 0; i < 4; ++i) {
    CHECK(merged.mean()(i) == Approx(single.mean()(i)).epsilon(1e-12));
    CHECK(merged.var()(i) == Approx(single.var()(i)).epsilon(1e-12));
  }
  // A rank with no data still takes part and ends with the same statistics.
  RunningMeanStd sparse(4);
  update_global(sparse, r == 0 ? parts[0] : Eigen::MatrixXd(4, 0), *comm);
  RunningMeanStd only0(4);
  only0.update(parts[0]);
  CHECK(sparse.count() == only0.count());
  CHECK((sparse.mean() - only0.mean()).norm() < 1e-12);
}

TEST_CASE("MPI: after every update all ranks hold bit-identical parameters", "[ppo][mpi]") {
  auto comm = world();
  const int K = comm->size();
  auto algo = trainer(4, 64, comm);  // 2 minibatches per epoch
  CHECK(algo.env_offset() == 4 * comm->rank());
  CHECK(algo.global_envs() == 4 * K);
  for (int u = 0; u < 3; ++u) {
    const UpdateStats st = algo.update();
    CHECK(st.env_steps == (u + 1) * 32 * 4 * K);  // every rank counts every rank's steps
    const std::vector<std::uint64_t> all = gather_params(algo.model().params(), *comm);
    const std::size_t P = static_cast<std::size_t>(algo.model().params().size());
    for (int q = 1; q < K; ++q)
      CHECK(std::equal(all.begin(), all.begin() + P, all.begin() + static_cast<std::ptrdiff_t>(q * P)));
  }
  // The ranks' rollouts differ (environments numbered globally), so agreement is not trivial:
  // each rank's own first environment starts elsewhere.
  const Eigen::VectorXf o = envs::Pendulum().reset(derive_seed(11, static_cast<std::uint64_t>(algo.env_offset()) << 32));
  std::vector<std::uint64_t> mine = {static_cast<std::uint64_t>(std::llround(1e6 * o(2)))};
  const auto firsts = comm->allgather(mine);
  if (K > 1) CHECK(firsts[0] != firsts[1]);
}

TEST_CASE("MPI: one update of K ranks x E environments equals one single-process update on K*E", "[ppo][mpi]") {
  auto comm = world();
  const int K = comm->size();
  const Index E = 4;
  // One minibatch per epoch on both sides, so both see the same samples in every gradient step.
  auto parallel = trainer(E, 1 << 20, comm);
  auto single = trainer(E * K, 1 << 20, nullptr);
  const UpdateStats a = parallel.update(), b = single.update();
  CHECK(a.env_steps == b.env_steps);
  CHECK(a.episodes == b.episodes);
  CHECK(a.approx_kl == Approx(b.approx_kl).epsilon(1e-3));
  CHECK(a.policy_loss == Approx(b.policy_loss).epsilon(1e-3).margin(1e-6));
  CHECK(a.value_loss == Approx(b.value_loss).epsilon(1e-3));
  CHECK(a.explained_variance == Approx(b.explained_variance).epsilon(1e-3).margin(1e-6));
  const Eigen::VectorXf& p = parallel.model().params();
  const Eigen::VectorXf& q = single.model().params();
  const Eigen::VectorXf p0 = trainer(E, 1 << 20, nullptr).model().params();  // initial parameters
  const double moved = (q - p0).cwiseAbs().maxCoeff();
  const double diff = (p - q).cwiseAbs().maxCoeff();
  CHECK(moved > 1e-4);          // the update did something …
  CHECK(diff < 1e-3 * moved);   // … and the same thing on both sides
  CHECK((parallel.obs_normalizer().mean() - single.obs_normalizer().mean()).norm() < 1e-9);
  CHECK(parallel.obs_normalizer().count() == single.obs_normalizer().count());
}

TEST_CASE("MPI: a collective checkpoint resumes every rank exactly, rank 0 alone writes it", "[ppo][mpi]") {
  auto comm = world();
  const int K = comm->size();
  const std::string path = "mpi_test_checkpoint.safetensors";
  if (comm->rank() == 0) std::remove(path.c_str());
  auto algo = trainer(4, 64, comm);
  algo.update();
  algo.save_checkpoint(path);
  const Eigen::VectorXf saved = algo.model().params();
  auto resumed = trainer(4, 64, comm);
  resumed.load_checkpoint(path);
  CHECK(resumed.updates() == 1);
  CHECK(resumed.env_steps() == algo.env_steps());
  CHECK(resumed.model().params() == saved);
  // Both continue identically from the restored state (environments restart their episodes alike),
  // and every rank still agrees.
  algo.load_checkpoint(path);
  algo.update(), resumed.update();
  CHECK(resumed.model().params() == algo.model().params());
  CHECK(resumed.model().params() != saved);
  const std::vector<std::uint64_t> all = gather_params(resumed.model().params(), *comm);
  const std::size_t P = static_cast<std::size_t>(saved.size());
  for (int q = 1; q < K; ++q) CHECK(std::equal(all.begin(), all.begin() + P, all.begin() + static_cast<std::ptrdiff_t>(q * P)));
  // The file is that of one process with all K·4 environments: it loads there, not into 4.
  auto whole = trainer(4 * K, 64, nullptr);
  CHECK_NOTHROW(whole.load_checkpoint(path));
  if (K > 1) {
    auto part = trainer(4, 64, nullptr);
    CHECK_THROWS_AS(part.load_checkpoint(path), ppo::Error);
  }
}

TEST_CASE("MPI: ranks with different horizons are refused by name", "[ppo][mpi]") {
  auto comm = world();
  if (comm->size() < 2) return;
  PPOConfig c = config(64);
  if (comm->rank() == 1) c.horizon = 16;
  try {
    PPO<envs::Pendulum> bad(std::vector<envs::Pendulum>(4), network(), c, comm);
    CHECK(false);
  } catch (const ppo::Error& e) {
    CHECK(std::string(e.what()).find("horizon") != std::string::npos);
  }
}

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  const int rc = Catch::Session().run(argc, argv);
  // The run fails if any rank failed.
  double failed = rc != 0 ? 1.0 : 0.0;
  MpiCollective().allreduce_sum(&failed, 1);
  return failed > 0 ? 1 : 0;
}
