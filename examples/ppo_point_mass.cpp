// Training a user-defined environment with ppo in under 40 lines (shown in README).
#include <ppo/ppo.hpp>
#include <cstdio>

// A point mass on a line: push it to the origin and stop there. Episodes of 100 steps.
struct PointMass {
  float x = 0, v = 0;
  int t = 0;
  ppo::Index obs_dim() const { return 2; }
  ppo::Index act_dim() const { return 1; }
  Eigen::VectorXf reset(std::uint64_t seed) {
    ppo::Rng rng(seed);
    x = static_cast<float>(rng.uniform(-1, 1)), v = 0, t = 0;
    return Eigen::Vector2f(x, v);
  }
  ppo::StepResult step(const Eigen::VectorXf& a) {
    const float u = std::clamp(a(0), -1.f, 1.f);
    v += 0.1f * u, x += 0.1f * v, ++t;
    return {Eigen::Vector2f(x, v), -(x * x + 0.1f * v * v), false, t == 100};
  }
};

int main() {
  ppo::PPOConfig config;
  config.horizon = 256, config.minibatch_size = 256, config.lr = 1e-3, config.seed = 7;
  ppo::ActorCritic<float> model(ppo::mlp<float>(2, {32, 32}, 1, ppo::Activation::kTanh, 0.01),
                                ppo::mlp<float>(2, {32, 32}, 1, ppo::Activation::kTanh, 1.0));
  ppo::PPO<PointMass> trainer(std::vector<PointMass>(8), std::move(model), config);
  trainer.train(200000, [](const ppo::UpdateStats& s) {
    if (s.update % 20 == 0) std::printf("update %3ld  return %7.2f  kl %.4f\n", long(s.update), s.mean_return, s.approx_kl);
    return true;
  });
  trainer.export_policy("point_mass_policy.safetensors");
  ppo::Policy policy(ppo::mlp<float>(2, {32, 32}, 1, ppo::Activation::kTanh, 0.01), "point_mass_policy.safetensors");
  Eigen::VectorXf obs = Eigen::Vector2f(0.8f, 0.f), action(1);
  for (int t = 0; t < 100; ++t) {
    policy.act(obs, action);
    obs(1) += 0.1f * std::clamp(action(0), -1.f, 1.f), obs(0) += 0.1f * obs(1);
  }
  std::printf("from x = 0.8 after 100 steps: x = %.3f, v = %.3f\n", obs(0), obs(1));
}
