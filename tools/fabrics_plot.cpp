// fabrics-plot: SVG plots written by the project (no plotting program needed).
//
//   fabrics-plot --log run/log.csv --out curve.svg
//       training curves of the example trainer: success and collision rates per update, held-out success
//   fabrics-plot --summary A.json [B.json ...] [--labels a,b,...] --out summary.svg [--title TEXT]
//       success / collision per scene from fabrics-eval --json outputs (one group per file)
//   fabrics-plot --step-times ROLLOUTS.json --out steps.svg
//       histogram of the control steps' wall times of a fabrics-eval --record DIR/rollouts.json
#include <fabrics/fabrics.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "plots.hpp"

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "fabrics-plot: %s\n"
               "usage: fabrics-plot --log LOG.csv --out FILE.svg\n"
               "       fabrics-plot --summary A.json [B.json ...] [--labels a,b,...] [--title TEXT] --out FILE.svg\n"
               "       fabrics-plot --step-times ROLLOUTS.json --out FILE.svg\n",
               why.c_str());
  std::exit(2);
}

std::string read(const std::string& path) { return fabrics::read_file(path); }

nlohmann::json read_json(const std::string& path) {
  try {
    return nlohmann::json::parse(read(path));
  } catch (const nlohmann::json::exception& e) {
    throw fabrics::Error("'" + path + "': not JSON: " + e.what());
  }
}

double number(const nlohmann::json& j, const std::string& path, const char* key) {
  if (!j.contains(key)) throw fabrics::Error("'" + path + "': no field '" + key + "' (not a fabrics-eval --json summary)");
  return j[key].is_number() ? j[key].get<double>() : static_cast<double>(NAN);
}

// File name without directory and extensions (".result.json" included).
std::string stem(const std::string& path) {
  const std::string s = path.substr(path.find_last_of('/') + 1);
  return s.substr(0, s.find('.'));
}

}  // namespace

int main(int argc, char** argv) {
  std::string log, steps, out, title, labels;
  std::vector<std::string> summaries;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--log") log = value();
    else if (k == "--step-times") steps = value();
    else if (k == "--summary") {
      summaries.push_back(value());
      while (i + 1 < argc && argv[i + 1][0] != '-') summaries.push_back(argv[++i]);
    } else if (k == "--labels") labels = value();
    else if (k == "--title") title = value();
    else if (k == "--out") out = value();
    else if (k == "--help" || k == "-h") usage("help");
    else usage("unknown option '" + k + "'");
  }
  if (out.empty()) usage("--out is required");
  if (static_cast<int>(!log.empty()) + static_cast<int>(!steps.empty()) + static_cast<int>(!summaries.empty()) != 1)
    usage("give exactly one of --log, --summary, --step-times");
  try {
    std::string svg;
    if (!log.empty()) {
      const std::string csv = read(log);
      if (csv.rfind("update,env_steps,", 0) != 0) throw fabrics::Error("'" + log + "': not a trainer log.csv (header must start 'update,env_steps,')");
      svg = plots::training_curve(csv);
    } else if (!steps.empty()) {
      const nlohmann::json j = read_json(steps);
      if (!j.contains("rollouts")) throw fabrics::Error("'" + steps + "': no field 'rollouts' (not a rollouts.json of fabrics-eval --record)");
      std::vector<double> us;
      for (const auto& r : j["rollouts"])
        if (r.contains("step_times"))
          for (const auto& t : r["step_times"]) us.push_back(1e6 * t.get<double>());
      svg = plots::histogram({title.empty() ? "control step wall time" : title, "µs", "steps", false}, us);
    } else {
      std::vector<std::string> names;
      for (std::size_t a = 0; a < labels.size();) {
        const std::size_t c = std::min(labels.find(',', a), labels.size());
        names.push_back(labels.substr(a, c - a));
        a = c + 1;
      }
      if (!names.empty() && names.size() != summaries.size())
        throw fabrics::Error("--labels has " + std::to_string(names.size()) + " names for " + std::to_string(summaries.size()) + " summaries");
      std::vector<std::vector<double>> v(3);
      for (std::size_t i = 0; i < summaries.size(); ++i) {
        const nlohmann::json j = read_json(summaries[i]);
        v[0].push_back(number(j, summaries[i], "success_keypoint"));
        v[1].push_back(number(j, summaries[i], "success_strict"));
        v[2].push_back(number(j, summaries[i], "collision"));
        if (names.size() < summaries.size()) names.push_back(stem(summaries[i]));
      }
      svg = plots::bar_chart({title.empty() ? "success and collision per scene" : title, "", "share of problems", true}, names,
                             {{"success (keypoint)", "#1f5fbf"}, {"success (strict)", "#6fa8dc"}, {"collision", "#d0452f"}}, v);
    }
    fabrics::write_file_atomic(out, svg);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fabrics-plot: %s\n", e.what());
    return 1;
  }
}
