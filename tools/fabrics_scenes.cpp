// fabrics-scenes: writes a problem set of procedural scenes (thesis 3.4.1.2) with rejection-sampled
// start and goal (3.4.1.1), deterministic per seed.
//
//   fabrics-scenes --family forest|shelves|flying|flying-moving|wall --count N --seed S
//                  [--robot panda|ur5e] [--frame NAME] --out FILE.json
#include <fabrics/fabrics.hpp>
#include <fabrics/sim/scenes.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace {
[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "fabrics-scenes: %s\nusage: fabrics-scenes --family forest|shelves|flying|flying-moving|wall --count N --seed S\n"
               "                      [--robot %s] [--frame NAME] --out FILE.json\n",
               why.c_str(), fabrics::robot_names("|").c_str());
  std::exit(2);
}

template <int N>
fabrics::ProblemSet make(const fabrics::RobotModel<N>& model, const std::string& family, int count, unsigned long long seed,
                         const std::string& frame) {
  using namespace fabrics;
  ProblemSet set;
  set.robot = model.name;
  for (int i = 0; i < count; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "%s-%04d", family.c_str(), i);
    set.problems.push_back(family_problem(model, family, frame, seed, static_cast<std::uint64_t>(i), name));
  }
  return set;
}
}  // namespace

int main(int argc, char** argv) {
  std::string family, robot = "panda", frame, out;
  int count = 100;
  unsigned long long seed = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--family") family = value();
    else if (k == "--count") count = std::atoi(value().c_str());
    else if (k == "--seed") seed = std::strtoull(value().c_str(), nullptr, 10);
    else if (k == "--robot") robot = value();
    else if (k == "--frame") frame = value();
    else if (k == "--out") out = value();
    else usage("unknown option '" + k + "'");
  }
  bool known = false;
  for (const char* f : fabrics::scene_families()) known |= family == f;
  if (!known) usage("--family must be forest, shelves, flying, flying-moving or wall");
  if (out.empty()) usage("--out is required");
  if (count < 1) usage("--count must be positive");
  try {
    fabrics::ProblemSet set;
    const fabrics::RobotEntry* entry = fabrics::find_robot(robot);
    if (!entry) usage("--robot must be one of " + fabrics::robot_names());
    const std::string goal_frame = frame.empty() ? entry->goal_frame : frame;
    set = fabrics::with_robot(robot, [&](const auto& m) { return make(m, family, count, seed, goal_frame); });
    fabrics::save_problem_set(set, out);
    std::printf("fabrics-scenes: wrote %d %s problems to %s\n", count, family.c_str(), out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fabrics-scenes: %s\n", e.what());
    return 1;
  }
}
