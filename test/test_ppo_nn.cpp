// ppo networks: finite-difference gradient checks (double) of every layer and of composites,
// orthogonal initialisation, PyTorch layout of Conv3d, the malloc guard on the thesis network.
#include <catch2/catch.hpp>

#include <ppo/ppo.hpp>

#include <cmath>
#include <limits>
#include <memory>

using namespace ppo;
using MatD = Eigen::MatrixXd;

namespace {

// Forbids heap allocation by Eigen for its lifetime (re-allowed even when a check throws).
struct MallocGuard {
  MallocGuard() { Eigen::internal::set_is_malloc_allowed(false); }
  ~MallocGuard() { Eigen::internal::set_is_malloc_allowed(true); }
};

// L = Σ w ⊙ y(x; p). Checks ∂L/∂p (all or a random subset of coordinates) and ∂L/∂x against
// central differences; tolerance scaled to the magnitude as in pinocchio's derivative tests.
void check_gradients(const Layer<double>& layer, Index batch, std::uint64_t seed, Index max_coords = 400,
                     double tol = 1e-6) {
  Rng rng(seed);
  Eigen::VectorXd p(layer.num_params());
  layer.init(p.data(), rng);
  for (Index i = 0; i < p.size(); ++i) p(i) += 0.1 * rng.normal();  // non-zero biases too
  MatD x(layer.in_dim(), batch), w(layer.out_dim(), batch);
  for (Index i = 0; i < x.size(); ++i) x(i) = rng.normal();
  for (Index i = 0; i < w.size(); ++i) w(i) = rng.normal();
  Eigen::VectorXd scratch(layer.scratch_size(batch));
  MatD y(layer.out_dim(), batch);
  auto loss = [&](const Eigen::VectorXd& pp, const MatD& xx) {
    MatD yy(layer.out_dim(), batch);
    Eigen::VectorXd s(layer.scratch_size(batch));
    layer.forward(pp.data(), xx, yy, s.data(), internal::GemmBuffers<double>{});
    return (yy.array() * w.array()).sum();
  };
  layer.forward(p.data(), x, y, scratch.data(), internal::GemmBuffers<double>{});
  Eigen::VectorXd g = Eigen::VectorXd::Zero(p.size());
  MatD dx(layer.in_dim(), batch);
  Layer<double>::MRef dx_ref(dx);
  layer.backward(p.data(), x, y, w, &dx_ref, g.data(), scratch.data(), internal::GemmBuffers<double>{});
  const double h = 1e-6;
  auto coords = [&](Index n) {
    std::vector<Index> c;
    if (n <= max_coords) {
      for (Index i = 0; i < n; ++i) c.push_back(i);
    } else {
      for (Index i = 0; i < max_coords; ++i) c.push_back(static_cast<Index>(rng.below(n)));
    }
    return c;
  };
  for (Index i : coords(p.size())) {
    Eigen::VectorXd a = p, b = p;
    a(i) += h, b(i) -= h;
    const double fd = (loss(a, x) - loss(b, x)) / (2 * h);
    INFO(layer.spec() << " parameter " << i);
    REQUIRE(g(i) == Approx(fd).margin(tol * (1 + std::abs(fd))));
  }
  for (Index i : coords(x.size())) {
    MatD a = x, b = x;
    a(i) += h, b(i) -= h;
    const double fd = (loss(p, a) - loss(p, b)) / (2 * h);
    INFO(layer.spec() << " input " << i);
    REQUIRE(dx(i) == Approx(fd).margin(tol * (1 + std::abs(fd))));
  }
}

}  // namespace

TEST_CASE("Linear, activations and Flatten: gradients match finite differences", "[ppo][nn]") {
  check_gradients(Linear<double>(5, 3), 4, 1);
  check_gradients(Elementwise<double>(Activation::kTanh, 6), 3, 2);
  check_gradients(Elementwise<double>(Activation::kELU, 6), 3, 3);
  check_gradients(Elementwise<double>(Activation::kReLU, 6), 3, 4);  // kinks have measure zero
  check_gradients(Flatten<double>(7), 2, 5);
}

TEST_CASE("Conv3d: gradients match finite differences for several kernels and strides", "[ppo][nn]") {
  // Both paths: im2col + GEMM, and the direct lane-vectorised one (one padded chunk, several chunks).
  auto conv = [](Conv3d<double> c, bool direct) {
    c.set_direct_min_batch(direct ? 1 : std::numeric_limits<Index>::max());
    return c;
  };
  for (bool direct : {false, true})
    for (Index batch : {Index(2), Index(5), Index(17)}) {
      check_gradients(conv(Conv3d<double>(Volume{2, 5, 5, 5}, 3, 3, 2), direct), batch, 11);
      check_gradients(conv(Conv3d<double>(Volume{3, 6, 5, 4}, 2, {2, 3, 1}, {1, 2, 3}), direct), batch, 12);
      check_gradients(conv(Conv3d<double>(Volume{1, 4, 4, 4}, 4, 4, 1), direct), batch, 13);   // kernel = input
      check_gradients(conv(Conv3d<double>(Volume{2, 4, 4, 3}, 11, 2, 1), direct), batch, 14);  // > one register block
    }
  // Both paths give the same outputs.
  Conv3d<double> direct(Volume{3, 7, 6, 5}, 9, 3, 2), im2col = direct;
  direct.set_direct_min_batch(1);
  im2col.set_direct_min_batch(std::numeric_limits<Index>::max());
  Eigen::VectorXd p(direct.num_params());
  Rng rng(4);
  direct.init(p.data(), rng);
  MatD x = MatD::Random(direct.in_dim(), 6), y1(direct.out_dim(), 6), y2(direct.out_dim(), 6);
  Eigen::VectorXd s(direct.scratch_size(6));
  direct.forward(p.data(), x, y1, s.data(), internal::GemmBuffers<double>{});
  im2col.forward(p.data(), x, y2, s.data(), internal::GemmBuffers<double>{});
  REQUIRE((y1 - y2).norm() < 1e-12 * (1 + y1.norm()));
}

TEST_CASE("Conv3d: PyTorch layout and a hand-computed output", "[ppo][nn]") {
  // One input channel 2×2×3, one filter 1×1×2, stride 1: y[d,h,w] = w0·x[d,h,w] + w1·x[d,h,w+1] + b.
  Conv3d<double> conv(Volume{1, 2, 2, 3}, 1, {1, 1, 2}, {1, 1, 1});
  REQUIRE(conv.output().d == 2);
  REQUIRE(conv.output().w == 2);
  Eigen::VectorXd p(3);
  p << 2.0, -1.0, 0.5;  // weight [1,1,1,1,2] then bias
  MatD x(12, 1);
  for (int i = 0; i < 12; ++i) x(i) = i * i;  // x index (d·2 + h)·3 + w
  MatD y(8, 1);
  Eigen::VectorXd s(conv.scratch_size(1));
  conv.forward(p.data(), x, y, s.data(), internal::GemmBuffers<double>{});
  for (int d = 0; d < 2; ++d)
    for (int h = 0; h < 2; ++h)
      for (int w = 0; w < 2; ++w) {
        const double x0 = x((d * 2 + h) * 3 + w), x1 = x((d * 2 + h) * 3 + w + 1);
        REQUIRE(y((d * 2 + h) * 2 + w) == Approx(2.0 * x0 - x1 + 0.5));
      }
  std::vector<TensorInfo> t;
  conv.describe("c.", 0, t);
  REQUIRE(t[0].shape == std::vector<Index>{1, 1, 1, 1, 2});
}

TEST_CASE("Sequential and Heads: gradients through composites", "[ppo][nn]") {
  auto seq = mlp<double>(4, {6, 5}, 2, Activation::kELU, 1.0);
  check_gradients(*seq, 3, 21);
  Heads<double> heads(2 * 4 * 4 * 4 + 3 + 2);  // a volume head, a flat head, 2 unread inputs
  auto vol = std::make_unique<Sequential<double>>();
  vol->add(std::make_unique<Conv3d<double>>(Volume{2, 4, 4, 4}, 3, 2, 2));
  vol->act(Activation::kReLU);
  vol->add(std::make_unique<Flatten<double>>(3 * 8));
  heads.add("vol", 0, std::move(vol));
  heads.add("flat", 128, mlp<double>(3, {4}, 4, Activation::kTanh, 1.0));
  REQUIRE(heads.out_dim() == 24 + 4);
  check_gradients(heads, 2, 22);
  REQUIRE_THROWS_AS(heads.add("overlap", 127, mlp<double>(3, {}, 1, Activation::kTanh, 1.0)), ppo::Error);
  REQUIRE_THROWS_AS(heads.add("outside", 132, mlp<double>(3, {}, 1, Activation::kTanh, 1.0)), ppo::Error);
}

TEST_CASE("The thesis network: shapes, sampled finite-difference gradients", "[ppo][nn]") {
  ThesisInputs in;
  in.proprio = 9;
  auto net = thesis_network<double>(in, 4, 0.01);
  REQUIRE(net->in_dim() == 16 * 16 * 16 * 3 + 20 * 20 * 20 + 9);
  const auto& heads = net->layer(0);
  REQUIRE(heads.out_dim() == 32 * 2 * 2 * 2 + 16 * 2 * 2 * 2 + 256);  // 256 + 128 + 256 (Table 3.4)
  REQUIRE(net->out_dim() == 4);
  check_gradients(*net, 2, 31, 150, 1e-5);
}

TEST_CASE("Orthogonal initialisation: WWᵀ = gain²·I for wide and tall weights", "[ppo][nn]") {
  Rng rng(7);
  const Eigen::MatrixXd wide = internal::orthogonal(4, 9, 2.0, rng);
  REQUIRE((wide * wide.transpose() - 4.0 * Eigen::MatrixXd::Identity(4, 4)).norm() < 1e-10);
  const Eigen::MatrixXd tall = internal::orthogonal(9, 4, 1.0, rng);
  REQUIRE((tall.transpose() * tall - Eigen::MatrixXd::Identity(4, 4)).norm() < 1e-10);
}

TEST_CASE("Network passes of the thesis network do not allocate after reserve", "[ppo][nn][malloc]") {
  ThesisInputs in;
  in.proprio = 40;
  Network<float> net("actor", thesis_network<float>(in, 8, 0.01));
  Eigen::VectorXf p(net.num_params()), g = Eigen::VectorXf::Zero(net.num_params());
  Rng rng(3);
  net.init(p.data(), rng);
  Workspace<float> ws;
  net.reserve(ws, 4);
  Eigen::MatrixXf x = Eigen::MatrixXf::Random(net.in_dim(), 4), dy = Eigen::MatrixXf::Random(8, 4);
  bool finite = false;
  {
    MallocGuard guard;
    auto y = net.forward(p.data(), ws, x);
    net.backward(p.data(), ws, x, dy, g.data());
    finite = y.allFinite() && g.allFinite();
  }
  REQUIRE(finite);
  // A smaller batch reuses the same buffers.
  {
    MallocGuard guard;
    net.forward(p.data(), ws, x.leftCols(3));
    net.backward(p.data(), ws, x.leftCols(3), dy.leftCols(3), g.data());
  }
  REQUIRE(g.norm() > 0);
  // The guard is armed: an allocating expression throws.
  {
    MallocGuard guard;
    REQUIRE_THROWS(Eigen::MatrixXf(x * x.transpose()));
  }
  // Bad input is named.
  Eigen::MatrixXf wrong(net.in_dim() - 1, 1);
  REQUIRE_THROWS_WITH(net.forward(p.data(), ws, wrong), Catch::Contains("actor"));
  Eigen::MatrixXf big(net.in_dim(), 5);
  REQUIRE_THROWS_WITH(net.forward(p.data(), ws, big), Catch::Contains("capacity"));
}
