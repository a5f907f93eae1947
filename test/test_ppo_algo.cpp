// ppo algorithm pieces: Gaussian log-prob/entropy, PPO and value losses (finite differences),
// Adam against hand-computed steps, GAE against a hand-worked example, normaliser merge,
// determinism, checkpoints and their rejection, policy export, and the Pendulum learning test.
#include <catch2/catch.hpp>

#include <ppo/envs/pendulum.hpp>
#include <ppo/ppo.hpp>

#include <dirent.h>
#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

using namespace ppo;
using MatD = Eigen::MatrixXd;

TEST_CASE("Diagonal Gaussian: log-prob is the normal density, entropy its closed form, gradients", "[ppo][dist]") {
  DiagGaussian<double> d;
  MatD mean(2, 3), act(2, 3);
  mean << 0.1, -0.4, 1.0, 0.3, 0.0, -2.0;
  act << 0.5, -0.1, 0.2, -0.2, 1.0, -1.5;
  Eigen::VectorXd ls(2);
  ls << -0.3, 0.4;
  Eigen::RowVectorXd lp(3);
  d.log_prob(mean, ls, act, lp);
  for (int b = 0; b < 3; ++b) {
    double pdf = 1;
    for (int i = 0; i < 2; ++i) {
      const double s = std::exp(ls(i));
      pdf *= std::exp(-0.5 * std::pow((act(i, b) - mean(i, b)) / s, 2)) / (s * std::sqrt(2 * M_PI));
    }
    REQUIRE(lp(b) == Approx(std::log(pdf)));
  }
  // Entropy of N(μ, σ²) in each dimension: ½ log(2πeσ²).
  REQUIRE(d.entropy(ls) == Approx(0.5 * std::log(2 * M_PI * M_E * std::exp(2 * ls(0))) +
                                  0.5 * std::log(2 * M_PI * M_E * std::exp(2 * ls(1)))));
  // Gradients of Σ w·log π against finite differences.
  Eigen::RowVectorXd w(3);
  w << 0.7, -1.2, 0.4;
  MatD dmean(2, 3);
  Eigen::VectorXd dls = Eigen::VectorXd::Zero(2);
  d.log_prob_backward(mean, ls, act, w, dmean, dls);
  auto f = [&](const MatD& m, const Eigen::VectorXd& l) {
    Eigen::RowVectorXd out(3);
    d.log_prob(m, l, act, out);
    return (out.array() * w.array()).sum();
  };
  const double h = 1e-6;
  for (int i = 0; i < 6; ++i) {
    MatD a = mean, b = mean;
    a(i) += h, b(i) -= h;
    REQUIRE(dmean(i) == Approx((f(a, ls) - f(b, ls)) / (2 * h)).epsilon(1e-6));
  }
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd a = ls, b = ls;
    a(i) += h, b(i) -= h;
    REQUIRE(dls(i) == Approx((f(mean, a) - f(mean, b)) / (2 * h)).epsilon(1e-6));
  }
  // Clamped log σ: no gradient, entropy at the bound.
  Eigen::VectorXd low(2);
  low << -9.0, 0.0;
  Eigen::VectorXd dlow = Eigen::VectorXd::Zero(2);
  d.log_prob_backward(mean, low, act, w, dmean, dlow);
  REQUIRE(dlow(0) == 0.0);
  REQUIRE(d.entropy(low) == Approx(2 * (0.5 + kHalfLog2Pi) - 5.0));
}

TEST_CASE("PPO loss: clipped surrogate, clipped value loss and bounds loss match finite differences", "[ppo][loss]") {
  DiagGaussian<double> d;
  LossCoefficients c;
  c.bounds_coef = 0.3;
  c.value_coef = 0.7;
  const int n = 6;
  MatD mean(2, n), act(2, n);
  Rng rng(5);
  for (int i = 0; i < 2 * n; ++i) mean(i) = 1.5 * rng.normal(), act(i) = mean(i) + 0.5 * rng.normal();
  Eigen::VectorXd ls(2);
  ls << -0.2, 0.1;
  Eigen::RowVectorXd lp(n);
  d.log_prob(mean, ls, act, lp);
  // Old log-probs spread so that some ratios fall outside [1 − ε, 1 + ε] (clipped, zero gradient).
  Eigen::RowVectorXd old_lp(n), adv(n), ret(n), old_v(n), value(n);
  const double shifts[n] = {0.0, 0.5, -0.5, 0.05, -0.3, 0.4};
  for (int b = 0; b < n; ++b) {
    old_lp(b) = lp(b) + shifts[b];
    adv(b) = rng.normal();
    ret(b) = rng.normal();
    old_v(b) = rng.normal();
    value(b) = old_v(b) + (b % 2 ? 0.5 : 0.05);  // half beyond the value clip
  }
  auto run = [&](const MatD& m, const Eigen::VectorXd& l, const Eigen::RowVectorXd& v, MatD* dm,
                 Eigen::RowVectorXd* dv, Eigen::VectorXd* dl) {
    MatD dmean(2, n);
    Eigen::RowVectorXd dval(n), work(n);
    Eigen::VectorXd dls = Eigen::VectorXd::Zero(2);
    const LossStats st = ppo_loss(d, c, m, l, v, act, old_lp.data(), adv.data(), ret.data(), old_v.data(), n,
                                  dmean, dval, dls, work);
    if (dm) *dm = dmean, *dv = dval, *dl = dls;
    return st;
  };
  MatD dm;
  Eigen::RowVectorXd dv;
  Eigen::VectorXd dl;
  const LossStats st = run(mean, ls, value, &dm, &dv, &dl);
  REQUIRE(st.clip_fraction > 0);
  REQUIRE(st.clip_fraction < 1);
  auto total = [&](const LossStats& s) { return s.policy_loss + c.value_coef * s.value_loss + c.bounds_coef * s.bounds_loss; };
  const double h = 1e-6;
  for (int i = 0; i < 2 * n; ++i) {
    MatD a = mean, b = mean;
    a(i) += h, b(i) -= h;
    REQUIRE(dm(i) == Approx((total(run(a, ls, value, nullptr, nullptr, nullptr)) -
                              total(run(b, ls, value, nullptr, nullptr, nullptr))) / (2 * h)).margin(1e-6));
  }
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd a = ls, b = ls;
    a(i) += h, b(i) -= h;
    REQUIRE(dl(i) == Approx((total(run(mean, a, value, nullptr, nullptr, nullptr)) -
                              total(run(mean, b, value, nullptr, nullptr, nullptr))) / (2 * h)).margin(1e-6));
  }
  for (int i = 0; i < n; ++i) {
    Eigen::RowVectorXd a = value, b = value;
    a(i) += h, b(i) -= h;
    REQUIRE(dv(i) == Approx((total(run(mean, ls, a, nullptr, nullptr, nullptr)) -
                              total(run(mean, ls, b, nullptr, nullptr, nullptr))) / (2 * h)).margin(1e-6));
  }
  // Ratio 1 everywhere: the surrogate is −mean(A) and the KL estimate is zero.
  old_lp = lp;
  const LossStats same = run(mean, ls, value, nullptr, nullptr, nullptr);
  REQUIRE(same.policy_loss == Approx(-adv.mean()));
  REQUIRE(same.approx_kl == Approx(0.0).margin(1e-12));
  REQUIRE(same.clip_fraction == 0.0);
}

TEST_CASE("GAE: a hand-worked rollout with a termination and a truncation", "[ppo][gae]") {
  // T = 3 steps, E = 2 environments, γ = 0.9, λ = 0.5.
  // env 0: r = 1, 2, 3; V = 0.5, 1.0, 1.5; terminates at t = 1; V' = [1.0, -, 2.0].
  // env 1: r = 0, 1, 1; V = 0.2, 0.4, 0.6; truncated at t = 0 with V(final) = 5; V' = [5, 0.6, 0.8].
  const double r[6] = {1, 0, 2, 1, 3, 1};
  const double v[6] = {0.5, 0.2, 1.0, 0.4, 1.5, 0.6};
  const double nv[6] = {1.0, 5.0, 123.0 /*ignored: terminated*/, 0.6, 2.0, 0.8};
  const std::uint8_t term[6] = {0, 0, 1, 0, 0, 0}, trunc[6] = {0, 1, 0, 0, 0, 0};
  double adv[6], ret[6];
  gae(r, v, nv, term, trunc, 3, 2, 0.9, 0.5, adv, ret);
  // env 0: t=2: δ = 3 + 0.9·2 − 1.5 = 3.3; t=1 (terminal): δ = 2 − 1 = 1, Â = 1;
  //        t=0: δ = 1 + 0.9·1 − 0.5 = 1.4, Â = 1.4 + 0.45·1 = 1.85.
  REQUIRE(adv[4] == Approx(3.3));
  REQUIRE(adv[2] == Approx(1.0));
  REQUIRE(adv[0] == Approx(1.85));
  // env 1: t=2: δ = 1 + 0.72 − 0.6 = 1.12; t=1: δ = 1 + 0.54 − 0.4 = 1.14, Â = 1.14 + 0.45·1.12 = 1.644;
  //        t=0 (truncated): δ = 0 + 0.9·5 − 0.2 = 4.3, no carry-over: Â = 4.3.
  REQUIRE(adv[5] == Approx(1.12));
  REQUIRE(adv[3] == Approx(1.644));
  REQUIRE(adv[1] == Approx(4.3));
  for (int k = 0; k < 6; ++k) REQUIRE(ret[k] == Approx(adv[k] + v[k]));
}

TEST_CASE("Adam matches hand-computed steps, gradient clipping, schedules", "[ppo][optim]") {
  Adam<double> adam(2);
  Eigen::VectorXd p(2), g(2);
  p << 1.0, -2.0;
  g << 0.5, -4.0;
  adam.step(p, g, 0.1);
  // Step 1: m̂ = g, v̂ = g², Δ = lr·g/(|g| + ε).
  REQUIRE(p(0) == Approx(1.0 - 0.1 * 0.5 / (0.5 + 1e-8)));
  REQUIRE(p(1) == Approx(-2.0 + 0.1 * 4.0 / (4.0 + 1e-8)));
  Eigen::VectorXd g2(2);
  g2 << -1.0, 2.0;
  const Eigen::VectorXd p1 = p;
  adam.step(p, g2, 0.1);
  for (int i = 0; i < 2; ++i) {
    const double m = 0.9 * (0.1 * g(i)) + 0.1 * g2(i);
    const double v = 0.999 * (0.001 * g(i) * g(i)) + 0.001 * g2(i) * g2(i);
    const double mh = m / (1 - 0.81), vh = v / (1 - 0.999 * 0.999);
    REQUIRE(p(i) == Approx(p1(i) - 0.1 * mh / (std::sqrt(vh) + 1e-8)));
  }
  Eigen::VectorXd big(3);
  big << 3.0, 4.0, 0.0;
  REQUIRE(clip_grad_norm(big, 1.0) == Approx(5.0));
  REQUIRE(big.norm() == Approx(1.0).epsilon(1e-5));
  Eigen::VectorXd nan(1);
  nan << std::nan("");
  REQUIRE_THROWS_AS(clip_grad_norm(nan, 1.0), ppo::Error);
  LrScheduler s;
  s.kind = LrSchedule::kAdaptiveKl, s.lr = 1e-3, s.kl_target = 0.01;
  s.on_minibatch(0.05);
  REQUIRE(s.lr == Approx(1e-3 / 1.5));
  s.on_minibatch(0.001);
  REQUIRE(s.lr == Approx(1e-3));
  s.kind = LrSchedule::kLinear, s.initial = 1e-3;
  s.on_update(3, 4);
  REQUIRE(s.lr == Approx(2.5e-4));
}

TEST_CASE("RunningMeanStd: merged statistics of parts equal those of the whole", "[ppo][norm]") {
  Rng rng(9);
  Eigen::MatrixXd x(3, 50);
  for (Index i = 0; i < x.size(); ++i) x(i) = 3.0 + 2.0 * rng.normal();
  RunningMeanStd whole(3), a(3), b(3), one(3);
  whole.update(x);
  a.update(x.leftCols(17));
  b.update(x.rightCols(33));
  a.merge(b);
  for (Index j = 0; j < x.cols(); ++j) one.update_one(x.col(j));
  const Eigen::VectorXd mean = x.rowwise().mean();
  const Eigen::VectorXd var = (x.colwise() - mean).array().square().rowwise().mean();
  for (const RunningMeanStd* s : {&whole, &a, &one}) {
    REQUIRE((s->mean() - mean).norm() < 1e-12);
    REQUIRE((s->var() - var).norm() < 1e-10);
    REQUIRE(s->count() == 50);
  }
  Eigen::MatrixXd out(3, 50);
  whole.normalize(x, out, 1.5);
  REQUIRE(out.cwiseAbs().maxCoeff() <= 1.5);
  REQUIRE_THROWS_AS(whole.update(Eigen::MatrixXd(2, 1)), ppo::Error);
}

namespace {
PPO<envs::Pendulum> small_trainer(int threads, std::uint64_t seed, Index minibatch = 256) {
  PPOConfig c;
  c.horizon = 64;
  c.epochs = 2;
  c.minibatch_size = minibatch;
  c.shard_size = 64;
  c.threads = threads;
  c.seed = seed;
  c.scale_rewards = true;
  return PPO<envs::Pendulum>(std::vector<envs::Pendulum>(4),
                             ActorCritic<float>(mlp<float>(3, {16, 16}, 1, Activation::kTanh, 0.01),
                                                mlp<float>(3, {16, 16}, 1, Activation::kTanh, 1.0)),
                             c);
}
std::string temp_path(const std::string& name) { return std::string("ppo_test_") + name; }
std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void write_all(const std::string& path, const std::string& s) {
  std::ofstream out(path, std::ios::binary);
  out << s;
}
}  // namespace

TEST_CASE("PPO updates are deterministic per seed, with 1 or 2 threads", "[ppo][determinism]") {
  auto a = small_trainer(1, 42), b = small_trainer(1, 42), c = small_trainer(2, 42), d = small_trainer(1, 43);
  for (int i = 0; i < 3; ++i) a.update(), b.update(), c.update(), d.update();
  REQUIRE(a.model().params() == b.model().params());  // bit for bit
  REQUIRE(a.model().params() == c.model().params());  // shards fix the arithmetic, not the threads
  REQUIRE(a.model().params() != d.model().params());
}

TEST_CASE("Checkpoints round-trip, corrupt files are refused, writes are atomic", "[ppo][checkpoint]") {
  auto a = small_trainer(1, 7);
  a.update();
  const std::string path = temp_path("ckpt.safetensors");
  a.save_checkpoint(path);
  auto b = small_trainer(1, 99);
  b.load_checkpoint(path);
  REQUIRE(b.model().params() == a.model().params());
  REQUIRE(b.env_steps() == a.env_steps());
  REQUIRE(b.updates() == a.updates());
  REQUIRE(b.lr() == a.lr());
  REQUIRE((b.obs_normalizer().mean() - a.obs_normalizer().mean()).norm() == 0.0);
  // Both continue identically from the restored state (environments restart their episodes alike).
  a.load_checkpoint(path);
  a.update(), b.update();
  REQUIRE(b.model().params() == a.model().params());

  const std::string good = read_all(path);
  auto refused = [&](const std::string& bytes, const std::string& what) {
    const std::string bad = temp_path("bad.safetensors");
    write_all(bad, bytes);
    auto c = small_trainer(1, 1);
    const Eigen::VectorXf before = c.model().params();
    INFO(what);
    REQUIRE_THROWS_AS(c.load_checkpoint(bad), ppo::Error);
    REQUIRE(c.model().params() == before);  // nothing half-loaded
    std::remove(bad.c_str());
  };
  refused(good.substr(0, good.size() - 9), "truncated data");
  refused(good.substr(0, 5), "no header length");
  std::string big_header = good;
  big_header[6] = '\x7f';
  refused(big_header, "header length beyond the file");
  std::uint64_t n = 0;
  std::memcpy(&n, good.data(), 8);
  std::string bad_json = good;
  bad_json[8 + n / 2] = '{';
  refused(bad_json, "corrupt JSON");
  std::string dtype = good;
  dtype.replace(dtype.find("\"F32\""), 5, "\"F16\"");
  refused(dtype, "unsupported dtype");
  std::string shape = good;
  const auto at = shape.find("\"shape\":[16,3]");
  REQUIRE(at != std::string::npos);
  shape.replace(at, 14, "\"shape\":[16,4]");
  refused(shape, "shape disagrees with offsets");
  auto other = PPO<envs::Pendulum>(std::vector<envs::Pendulum>(4),
                                   ActorCritic<float>(mlp<float>(3, {8}, 1, Activation::kTanh, 0.01),
                                                      mlp<float>(3, {8}, 1, Activation::kTanh, 1.0)),
                                   PPOConfig{});
  REQUIRE_THROWS_WITH(other.load_checkpoint(path), Catch::Contains("structure"));
  REQUIRE_THROWS_WITH(b.load_checkpoint(temp_path("missing.safetensors")), Catch::Contains("cannot open"));
  // A write that cannot happen leaves the previous file as it was.
  REQUIRE_THROWS_AS(a.save_checkpoint("/nonexistent-dir/ckpt.safetensors"), ppo::Error);
  REQUIRE(read_all(path) == good);
  std::remove(path.c_str());
}

TEST_CASE("Checkpoints: a corrupt one beside a good one, and a full disk while saving", "[ppo][checkpoint][edge]") {
  auto a = small_trainer(1, 21);
  a.update();
  const std::string good_path = temp_path("good.safetensors"), bad_path = temp_path("corrupt.safetensors");
  a.save_checkpoint(good_path);
  const std::string good = read_all(good_path);
  // Truncated and bit-flipped copies next to it: refused by name, the good file untouched and still loadable.
  for (const std::string& bytes : {good.substr(0, good.size() / 2), std::string(good).replace(good.size() - 64, 8, "\xff\xff\xff\xff\xff\xff\xff\x7f")}) {
    write_all(bad_path, bytes);
    auto b = small_trainer(1, 22);
    try {
      b.load_checkpoint(bad_path);
      // a flipped weight that still parses must be refused as non-finite, or load as finite values
      CHECK(b.model().params().allFinite());
    } catch (const ppo::Error& e) {
      CHECK(std::string(e.what()).find(bad_path) != std::string::npos);
    }
    CHECK(read_all(good_path) == good);
    b.load_checkpoint(good_path);
    CHECK(b.model().params() == a.model().params());
  }
  // Disk full: a file-size limit below the checkpoint's size makes the write fail (EFBIG, as ENOSPC
  // would); the save throws, the previous checkpoint is intact and no temporary file is left.
  a.update();
  struct rlimit old;
  REQUIRE(::getrlimit(RLIMIT_FSIZE, &old) == 0);
  void (*previous)(int) = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit small = old;
  small.rlim_cur = 1024;
  REQUIRE(::setrlimit(RLIMIT_FSIZE, &small) == 0);
  bool threw = false;
  try {
    a.save_checkpoint(good_path);
  } catch (const ppo::Error&) {
    threw = true;
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, previous);
  CHECK(threw);
  CHECK(read_all(good_path) == good);
  const std::string dir = ".";
  bool leftover = false;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d)) leftover |= std::string(e->d_name).rfind(good_path + ".tmp", 0) == 0;
    ::closedir(d);
  }
  CHECK_FALSE(leftover);
  std::remove(good_path.c_str());
  std::remove(bad_path.c_str());
}

TEST_CASE("Safetensors: a tensor added as a view writes the bytes of a copied one, and reads back", "[ppo][checkpoint]") {
  const std::vector<float> big{1.5f, -2.0f, 3.25f, 0.0f, 7.0f, -1e-3f};
  const std::vector<std::int64_t> idx{4, 5, 6};
  ppo::SafetensorsWriter copied, viewed;
  for (auto* w : {&copied, &viewed}) w->metadata("format", "test");
  copied.add("big", {2, 3}, big.data(), big.size());
  viewed.add_view("big", {2, 3}, big.data(), big.size());
  copied.add("idx", {3}, idx.data(), idx.size());
  viewed.add("idx", {3}, idx.data(), idx.size());
  REQUIRE(viewed.bytes() == copied.bytes());
  const std::string path = temp_path("view.safetensors");
  viewed.write(path);  // streamed from the caller's memory
  CHECK(read_all(path) == copied.bytes());
  const ppo::SafetensorsFile f = ppo::SafetensorsFile::load(path);
  std::vector<float> back(6);
  f.read("big", {2, 3}, back.data(), back.size());
  CHECK(back == big);
  std::vector<std::int64_t> ib(3);
  f.read("idx", {3}, ib.data(), ib.size());
  CHECK(ib == idx);
  CHECK(f.metadata("format") == "test");
  REQUIRE_THROWS_WITH(viewed.add_view("big", {6}, big.data(), big.size()), Catch::Contains("duplicate tensor 'big'"));
  REQUIRE_THROWS_WITH(viewed.add_view("odd", {4}, big.data(), big.size()), Catch::Contains("'odd' has 6 elements"));
  std::remove(path.c_str());
}

TEST_CASE("Policy export: ppo::Policy reproduces the trainer's deterministic action without allocating", "[ppo][policy]") {
  auto a = small_trainer(1, 3);
  a.update();
  const std::string path = temp_path("policy.safetensors");
  a.export_policy(path);
  Policy policy(mlp<float>(3, {16, 16}, 1, Activation::kTanh, 0.01), path);
  REQUIRE(policy.obs_dim() == 3);
  REQUIRE(policy.act_dim() == 1);
  Eigen::VectorXf obs(3), action(1);
  obs << 0.3f, -0.9f, 1.7f;
  Eigen::internal::set_is_malloc_allowed(false);
  try {
    policy.act(obs, action);
  } catch (...) {
    Eigen::internal::set_is_malloc_allowed(true);
    throw;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  REQUIRE(action(0) == Approx(a.act_deterministic(obs)(0)).epsilon(1e-6));
  REQUIRE_THROWS_WITH(Policy(mlp<float>(3, {16}, 1, Activation::kTanh, 0.01), path), Catch::Contains("structure"));
  Eigen::VectorXf wrong(2);
  REQUIRE_THROWS_AS(policy.act(wrong, action), ppo::Error);
  std::remove(path.c_str());
}

TEST_CASE("Policy ensemble: acts with the mean of the member actions without allocating and refuses mismatched members", "[ppo][policy]") {
  auto a = small_trainer(1, 3), b = small_trainer(1, 4);
  a.update(), b.update();
  const std::string pa = temp_path("member_a.safetensors"), pb = temp_path("member_b.safetensors");
  a.export_policy(pa), b.export_policy(pb);
  auto actor = [] { return mlp<float>(3, {16, 16}, 1, Activation::kTanh, 0.01); };
  Policy one_a(actor(), pa), one_b(actor(), pb), both(actor, {pa, pb}), twice(actor, {pa, pa});
  CHECK(both.members() == 2);
  CHECK(one_a.members() == 1);
  Eigen::VectorXf obs(3), ya(1), yb(1), y2(1), yt(1);
  ppo::Rng rng(5);
  double spread = 0;
  for (int k = 0; k < 20; ++k) {
    for (Index i = 0; i < 3; ++i) obs(i) = static_cast<float>(4 * rng.uniform() - 2);
    one_a.act(obs, ya), one_b.act(obs, yb);
    Eigen::internal::set_is_malloc_allowed(false);
    try {
      both.act(obs, y2), twice.act(obs, yt);
    } catch (...) {
      Eigen::internal::set_is_malloc_allowed(true);
      throw;
    }
    Eigen::internal::set_is_malloc_allowed(true);
    CHECK(y2(0) == Approx(0.5f * (ya(0) + yb(0))).margin(1e-6));
    CHECK(yt(0) == Approx(ya(0)).margin(1e-6));  // an export averaged with itself is itself
    spread = std::max(spread, static_cast<double>(std::abs(ya(0) - yb(0))));
  }
  CHECK(spread > 1e-3);  // the two seeds' policies differ, so the mean is a third action
  // A member of another network is refused naming its file.
  auto c = PPO<envs::Pendulum>(std::vector<envs::Pendulum>(4),
                               ActorCritic<float>(mlp<float>(3, {8}, 1, Activation::kTanh, 0.01), mlp<float>(3, {8}, 1, Activation::kTanh, 1.0)),
                               PPOConfig{});
  const std::string pc = temp_path("member_c.safetensors");
  c.export_policy(pc);
  REQUIRE_THROWS_WITH(Policy(actor, {pa, pc}), Catch::Contains("member_c") && Catch::Contains("structure"));
  REQUIRE_THROWS_WITH(Policy(actor, {}), Catch::Contains("at least one"));
  for (const std::string& p : {pa, pb, pc}) std::remove(p.c_str());
}

TEST_CASE("Behaviour cloning fits the policy mean to an expert, ignores zero-weight samples, deterministic", "[ppo][clone]") {
  // An expert of the Pendulum's observation (cos θ, sin θ, θ̇): a smooth nonlinear map in [−1, 1].
  auto expert = [](const Eigen::VectorXf& o) { return std::tanh(1.5f * o(1) - 0.4f * o(2) + 0.5f * o(0) * o(1)); };
  auto draw = [](ppo::Rng& rng, Eigen::Index n) {
    Eigen::MatrixXf obs(3, n);
    for (Eigen::Index k = 0; k < n; ++k) {
      const double th = (2 * rng.uniform() - 1) * M_PI, thd = (2 * rng.uniform() - 1) * 8.0;
      obs.col(k) << static_cast<float>(std::cos(th)), static_cast<float>(std::sin(th)), static_cast<float>(thd);
    }
    return obs;
  };
  ppo::Rng rng(11);
  const Eigen::Index n = 3000, junk = 1000;
  Eigen::MatrixXf obs(3, n + junk), act(1, n + junk), w(1, n + junk);
  obs << draw(rng, n), draw(rng, junk);
  for (Eigen::Index k = 0; k < n; ++k) act(0, k) = expert(obs.col(k)), w(0, k) = 1;
  for (Eigen::Index k = n; k < n + junk; ++k) act(0, k) = 5.0f, w(0, k) = 0;  // far off and weightless: must not pull
  const Eigen::MatrixXf test = draw(rng, 300);
  auto error = [&](PPO<envs::Pendulum>& t) {
    double e = 0;
    for (Eigen::Index k = 0; k < test.cols(); ++k) e += std::abs(t.act_deterministic(test.col(k))(0) - expert(test.col(k)));
    return e / static_cast<double>(test.cols());
  };
  CloneConfig cc;
  cc.epochs = 60;
  cc.minibatch_size = 200;
  cc.lr = 3e-3;
  cc.log_std = -1.25;
  auto a = small_trainer(1, 5);
  const double before = error(a);
  const CloneStats st = a.clone(obs, act, w, cc);
  const double after = error(a);
  INFO("mean |μ − expert| on fresh observations: before " << before << ", after " << after);
  REQUIRE(before > 0.2);   // the untrained policy does not already imitate
  REQUIRE(after < 0.06);   // measured 0.02 (a 16-16 tanh MLP)
  REQUIRE(st.train_loss.size() == 60);
  REQUIRE(st.train_loss.back() < 0.1 * st.train_loss.front());
  REQUIRE(st.train_samples == n + junk);
  REQUIRE((a.model().log_std().array() == -1.25f).all());
  // Held-back columns: the validation loss is reported and follows the training loss.
  CloneConfig cv = cc;
  cv.validation_fraction = 0.2;
  Eigen::MatrixXf o2 = obs.leftCols(n), a2 = act.leftCols(n), w2 = w.leftCols(n);
  auto v = small_trainer(1, 5);
  const CloneStats sv = v.clone(o2, a2, w2, cv);
  REQUIRE(sv.train_samples == n - 600);
  REQUIRE(sv.validation_loss.size() == 60);
  REQUIRE(sv.validation_loss.back() < 0.1 * sv.validation_loss.front() + 0.01);
  // Decoupled weight decay shrinks the actor's parameters (not the critic's, not log σ) and still fits.
  {
    CloneConfig cw = cc;
    cw.weight_decay = 3.0;  // lr·λ ≈ 1 %: a strong pull toward 0 over the 1,200 steps
    auto p0 = small_trainer(1, 5), pw = small_trainer(1, 5);
    const Eigen::VectorXf init = pw.model().params();
    p0.clone(obs, act, w, cc), pw.clone(obs, act, w, cw);
    const Eigen::Index co = pw.model().critic_offset(), lo = pw.model().log_std_offset();
    INFO("actor ‖θ‖: without decay " << p0.model().params().head(co).norm() << ", with " << pw.model().params().head(co).norm());
    CHECK(pw.model().params().head(co).norm() < 0.8 * p0.model().params().head(co).norm());
    CHECK(pw.model().params().segment(co, lo - co) == init.segment(co, lo - co));
    CHECK(error(pw) < 0.1);
    CloneConfig bad_decay = cc;
    bad_decay.weight_decay = -1;
    REQUIRE_THROWS_WITH(pw.clone(obs, act, w, bad_decay), Catch::Contains("weight_decay"));
  }
  // Input noise: a clone trained on noisy observations still fits a smooth expert, its draws come
  // from the seed alone (1 or 2 threads alike), and it cannot memorise labels that no smooth map
  // explains (random actions on a few points), which the same clone without noise fits closely.
  {
    CloneConfig cn = cc;
    cn.input_noise = 0.05;
    auto p1 = small_trainer(1, 5), p2 = small_trainer(2, 5);
    p1.clone(obs, act, w, cn), p2.clone(obs, act, w, cn);
    CHECK(p1.model().params() == p2.model().params());
    CHECK(p1.model().params() != a.model().params());  // the noise reached the training
    CHECK(error(p1) < 0.1);
    const Eigen::Index few = 40;
    Eigen::MatrixXf ro = draw(rng, few), ra(1, few), rw = Eigen::MatrixXf::Ones(1, few);
    for (Eigen::Index k = 0; k < few; ++k) ra(0, k) = static_cast<float>(2 * rng.uniform() - 1);
    CloneConfig cm = cc;
    cm.epochs = 400;
    cm.minibatch_size = few;
    cm.lr = 1e-2;
    CloneConfig cmn = cm;
    cmn.input_noise = 1.0;  // one running standard deviation of each observation entry
    auto q0 = small_trainer(1, 5), qn = small_trainer(1, 5);
    const double fit = q0.clone(ro, ra, rw, cm).train_loss.back(), noisy = qn.clone(ro, ra, rw, cmn).train_loss.back();
    INFO("random labels on " << few << " points: loss without noise " << fit << ", with σ = 1 " << noisy);
    CHECK(fit < 0.01);    // measured 7e-5
    CHECK(noisy > 0.1);   // measured 0.24 (the labels' variance is 1/3)
    CloneConfig bad_noise = cc;
    bad_noise.input_noise = -0.1;
    REQUIRE_THROWS_WITH(p1.clone(obs, act, w, bad_noise), Catch::Contains("input_noise"));
  }
  // Bit-identical for a seed, with 1 or 2 threads.
  auto b = small_trainer(1, 5), c = small_trainer(2, 5);
  b.clone(obs, act, w, cc), c.clone(obs, act, w, cc);
  REQUIRE(a.model().params() == b.model().params());
  REQUIRE(a.model().params() == c.model().params());
  // A fine-tune's critic warm-up: with the actor held, an update moves the critic alone (log σ
  // included in the held part); released, the actor moves again.
  a.set_actor_frozen(true);
  const Eigen::VectorXf held = a.model().params();
  const Eigen::Index co = a.model().critic_offset(), lo = a.model().log_std_offset();
  a.update();
  CHECK(a.model().params().head(co) == held.head(co));
  CHECK(a.model().params().tail(held.size() - lo) == held.tail(held.size() - lo));
  CHECK(a.model().params().segment(co, lo - co) != held.segment(co, lo - co));
  a.set_actor_frozen(false);
  a.update();
  CHECK(a.model().params().head(co) != held.head(co));
  // Wrong sizes and values are refused, naming the matrix.
  REQUIRE_THROWS_WITH(a.clone(obs.topRows(2), act, w, cc), Catch::Contains("observations"));
  REQUIRE_THROWS_WITH(a.clone(obs, act.leftCols(10), w, cc), Catch::Contains("actions"));
  Eigen::MatrixXf neg = w;
  neg(0, 3) = -1;
  REQUIRE_THROWS_WITH(a.clone(obs, act, neg, cc), Catch::Contains("weights"));
  CloneConfig bad = cc;
  bad.lr = 0;
  REQUIRE_THROWS_WITH(a.clone(obs, act, w, bad), Catch::Contains("lr"));
}

// Plain build only: the sanitize test preset excludes it by name (CMakePresets.json; README "What the
// tests show"): its claim is statistical, and the code it runs runs under ASan in the determinism test.
TEST_CASE("PPO learns the Pendulum swing-up within 300k steps (mean deterministic return ≥ −200)", "[ppo][learning]") {
  PPOConfig c;
  c.horizon = 1024;
  c.epochs = 2;
  c.minibatch_size = 256;
  c.gamma = 0.95;
  c.lr = 1e-3;
  c.schedule = LrSchedule::kConstant;
  c.max_grad_norm = 0.5;
  c.seed = 1;
  PPO<envs::Pendulum> ppo(std::vector<envs::Pendulum>(4),
                          ActorCritic<float>(mlp<float>(3, {64, 64}, 1, Activation::kTanh, 0.01),
                                             mlp<float>(3, {64, 64}, 1, Activation::kTanh, 1.0)),
                          c);
  ppo.train(300000);
  REQUIRE(ppo.env_steps() <= 300000 + 4 * 1024);
  const double ret = envs::evaluate_pendulum([&](const Eigen::VectorXf& o) { return ppo.act_deterministic(o); }, 100, 2024);
  WARN("Pendulum mean deterministic return over 100 episodes: " << ret);
  REQUIRE(ret >= -200.0);
}
