// libFuzzer targets (clang -fsanitize=fuzzer,address,undefined; tools/fuzz.sh builds and runs them).
// One binary, the target chosen by the environment variable FABRICS_FUZZ_TARGET:
//   urdf         URDF loading (load_urdf<6>, base_link → tool0)
//   problem_set  problem-set JSON (parse_problem_set + validate against the Panda)
//   mbm          MotionBenchMaker / MoveIt scene and request YAML (tools/mbm_yaml.hpp)
//   checkpoint   PPO checkpoint loading (safetensors; PPO::load_checkpoint)
//   fabric       the Panda fabric step fed arbitrary states, goals and obstacles
// Every input must end in a result or a clear exception (fabrics::Error / ppo::Error); a crash, a
// sanitizer report, another exception type, or a non-finite or limit-violating step aborts.
#include <fabrics/fabrics.hpp>
#include <ppo/envs/pendulum.hpp>
#include <ppo/ppo.hpp>

#include "../../tools/mbm_yaml.hpp"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

namespace {

std::string g_target;
std::string g_tmp;

std::string temp_file(const std::uint8_t* data, std::size_t size, const char* ext) {
  const std::string path = g_tmp + ext;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

void fuzz_urdf(const std::uint8_t* data, std::size_t size) {
  const std::string path = temp_file(data, size, ".urdf");
  try {
    // The model validates itself. 50 pruning samples instead of 2000: the sampling costs samples ×
    // self pairs, linear in a count the fuzzer need not explore (a 1,024-sphere model's 2000
    // samples take longer than the 10 s timeout under the sanitizers); the parse is what is fuzzed.
    fabrics::UrdfOptions o;
    o.self_pair_samples = 50;
    (void)fabrics::load_urdf<6>(path, "base_link", "tool0", o);
  } catch (const fabrics::Error&) {
  }
}

void fuzz_problem_set(const std::uint8_t* data, std::size_t size) {
  static const fabrics::RobotModel<7> panda = fabrics::robots::panda();
  try {
    const fabrics::ProblemSet s = fabrics::parse_problem_set(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
    s.validate(panda);
    (void)fabrics::parse_problem_set(fabrics::to_json(s), "round trip");  // what was accepted round-trips
  } catch (const fabrics::Error&) {
  }
}

void fuzz_mbm(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const YAML::Node root = mbm::parse_yaml(text, "fuzz.yaml");
    (void)mbm::scene_from_yaml(root, "fuzz.yaml");
  } catch (const fabrics::Error&) {
  }
  try {
    (void)mbm::request_from_yaml(mbm::parse_yaml(text, "fuzz.yaml"), "fuzz.yaml");
  } catch (const fabrics::Error&) {
  }
}

ppo::PPO<ppo::envs::Pendulum>* checkpoint_trainer() {
  static ppo::PPO<ppo::envs::Pendulum>* algo = [] {
    ppo::PPOConfig c;
    c.horizon = 4, c.minibatch_size = 8, c.epochs = 1;
    return new ppo::PPO<ppo::envs::Pendulum>(std::vector<ppo::envs::Pendulum>(2),
                                             ppo::ActorCritic<float>(ppo::mlp<float>(3, {4}, 1, ppo::Activation::kTanh, 0.01),
                                                                     ppo::mlp<float>(3, {4}, 1, ppo::Activation::kTanh, 1.0)),
                                             c);
  }();
  return algo;
}

void fuzz_checkpoint(const std::uint8_t* data, std::size_t size) {
  ppo::PPO<ppo::envs::Pendulum>* algo = checkpoint_trainer();
  const std::string path = temp_file(data, size, ".safetensors");
  try {
    algo->load_checkpoint(path);
    if (!algo->model().params().allFinite()) std::abort();  // load validates: never non-finite weights
  } catch (const ppo::Error&) {
  }
}

// Reads doubles from the input (raw bytes; NaN, Inf and huge values included).
struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  double next() {
    double x = 0;
    if (n >= 8) std::memcpy(&x, p, 8), p += 8, n -= 8;
    else n = 0;
    return x;
  }
  std::uint8_t byte() {
    if (!n) return 0;
    --n;
    return *p++;
  }
};

void fuzz_fabric(const std::uint8_t* data, std::size_t size) {
  static const fabrics::RobotModel<7> panda = fabrics::robots::panda();
  static fabrics::FabricController<7>* ctl = new fabrics::FabricController<7>(panda, fabrics::FabricParams{});
  Reader r{data, size};
  fabrics::World world;
  fabrics::FabricState<7> s;
  for (int j = 0; j < 7; ++j) s.q[j] = r.next(), s.qd[j] = r.next();
  Eigen::Isometry3d goal = Eigen::Isometry3d::Identity();
  goal.translation() = Eigen::Vector3d(r.next(), r.next(), r.next());
  const Eigen::Quaterniond q(r.next(), r.next(), r.next(), r.next());
  const int obstacles = r.byte() % 9;
  try {
    if (q.norm() > 1e-6 && std::isfinite(q.norm())) goal.linear() = q.normalized().toRotationMatrix();
    for (int k = 0; k < obstacles; ++k) {
      const int type = r.byte() % 4;
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = Eigen::Vector3d(r.next(), r.next(), r.next());
      const double a = r.next(), b = r.next(), c = r.next();
      fabrics::Obstacle o = type == 0   ? fabrics::Obstacle::box(Eigen::Vector3d(a, b, c), X)
                            : type == 1 ? fabrics::Obstacle::sphere(a, X.translation())
                            : type == 2 ? fabrics::Obstacle::cylinder(a, b, X)
                                        : fabrics::Obstacle::capsule(a, b, X);
      o.v_WO = Eigen::Vector3d(r.next(), 0, 0);
      world.add(o);  // validates
    }
    ctl->set_world(&world);
    ctl->set_goal(goal);
    const double dt = 1.0 / 60;
    const fabrics::FabricState<7> next = ctl->step(s, dt);
    if (!next.q.allFinite() || !next.qd.allFinite() || !next.qdd.allFinite()) std::abort();  // no silent NaN
    // From a viable state (within the limits and able to stop before them at half the acceleration
    // the limiter allows), the step stays within the limits.
    const Eigen::Array<double, 7, 1> a = panda.qdd_max.cwiseMin(0.5 * dt * panda.qddd_max).array();
    const Eigen::Array<double, 7, 1> room = (s.qd.array() > 0).select(panda.q_max.array() - s.q.array(), s.q.array() - panda.q_min.array());
    const bool inside = ((s.q.array() >= panda.q_min.array()) && (s.q.array() <= panda.q_max.array()) &&
                         (s.qd.array().abs() <= panda.qd_max.array()) && (s.qd.array().square() <= 0.5 * a * room))
                            .all();
    if (inside) {
      const double tol = 1e-9;
      if (((next.q.array() < panda.q_min.array() - tol) || (next.q.array() > panda.q_max.array() + tol) ||
           (next.qd.array().abs() > panda.qd_max.array() + tol) || (next.qdd.array().abs() > panda.qdd_max.array() + tol))
              .any())
        std::abort();
    }
  } catch (const fabrics::Error&) {
  }
  ctl->set_world(nullptr);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* t = std::getenv("FABRICS_FUZZ_TARGET");
  g_target = t ? t : "";
  if (g_target != "urdf" && g_target != "problem_set" && g_target != "mbm" && g_target != "checkpoint" && g_target != "fabric") {
    std::fprintf(stderr, "fabrics_fuzz: set FABRICS_FUZZ_TARGET to urdf, problem_set, mbm, checkpoint or fabric (got '%s')\n",
                 g_target.c_str());
    std::exit(2);
  }
  const char* dir = std::getenv("TMPDIR");
  g_tmp = std::string(dir ? dir : "/tmp") + "/fabrics_fuzz_" + std::to_string(::getpid());
  // FABRICS_FUZZ_WRITE_SEED=FILE (checkpoint target): writes the seed checkpoint of the corpus and exits.
  if (const char* seed = std::getenv("FABRICS_FUZZ_WRITE_SEED"); seed && g_target == "checkpoint") {
    checkpoint_trainer()->update();
    checkpoint_trainer()->save_checkpoint(seed);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (g_target == "urdf") fuzz_urdf(data, size);
  else if (g_target == "problem_set") fuzz_problem_set(data, size);
  else if (g_target == "mbm") fuzz_mbm(data, size);
  else if (g_target == "checkpoint") fuzz_checkpoint(data, size);
  else fuzz_fabric(data, size);
  return 0;
}
