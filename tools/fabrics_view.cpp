// fabrics-view: the rollout viewer from recorded rollouts. Merges the rollouts.json files that
// `fabrics-eval --record DIR` writes (e.g. pure fabrics and a policy on the same problems) into one
// self-contained HTML page (three.js inlined: opens offline, nothing is fetched).
//
//   fabrics-view ROLLOUTS.json [ROLLOUTS.json ...] --out viewer.html [--title TEXT] [--three FILE]
//
// Rollouts of the second and later files are named "<file's title>: <problem>" so both are told apart.
#include <fabrics/fabrics.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "viewer.hpp"

namespace {

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "fabrics-view: %s\n"
               "usage: fabrics-view ROLLOUTS.json [ROLLOUTS.json ...] --out viewer.html [--title TEXT] [--three FILE]\n"
               "  ROLLOUTS.json: written by fabrics-eval --record DIR (DIR/rollouts.json)\n",
               why.c_str());
  std::exit(2);
}

nlohmann::ordered_json load(const std::string& path) {
  const std::string text = fabrics::read_file(path, "recording");
  nlohmann::ordered_json j;
  try {
    j = nlohmann::ordered_json::parse(text);
  } catch (const std::exception& e) {
    throw fabrics::Error("'" + path + "': not JSON: " + e.what());
  }
  for (const char* k : {"robot", "rollouts"})
    if (!j.contains(k)) throw fabrics::Error("'" + path + "': no field '" + k + "' (not a rollouts.json of fabrics-eval --record)");
  if (!j["rollouts"].is_array() || j["rollouts"].empty()) throw fabrics::Error("'" + path + "': field 'rollouts' holds no rollout");
  for (std::size_t i = 0; i < j["rollouts"].size(); ++i) {
    const auto& r = j["rollouts"][i];
    for (const char* k : {"name", "frames", "time", "link_poses", "obstacle_poses", "ee", "goal", "obstacles", "links"})
      if (!r.contains(k)) throw fabrics::Error("'" + path + "': rollout " + std::to_string(i) + " has no field '" + k + "'");
    const std::size_t f = r["frames"].get<std::size_t>(), links = r["links"].get<std::size_t>(), obs = r["obstacles"].size();
    if (f == 0 || r["time"].size() != f || r["ee"].size() != 3 * f || r["link_poses"].size() != 7 * links * f ||
        r["obstacle_poses"].size() != 7 * obs * f)
      throw fabrics::Error("'" + path + "': rollout " + std::to_string(i) + " ('" + r["name"].get<std::string>() +
                           "'): frame arrays disagree with frames = " + std::to_string(f));
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> inputs;
  std::string out, title, three;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(k + " needs a value");
      return argv[++i];
    };
    if (k == "--out") out = value();
    else if (k == "--title") title = value();
    else if (k == "--three") three = value();
    else if (k == "--help" || k == "-h") usage("help");
    else if (!k.empty() && k[0] == '-') usage("unknown option '" + k + "'");
    else inputs.push_back(k);
  }
  if (inputs.empty()) usage("no rollouts file given");
  if (out.empty()) usage("--out is required");
  try {
    nlohmann::ordered_json all = load(inputs[0]);
    for (std::size_t f = 1; f < inputs.size(); ++f) {
      nlohmann::ordered_json more = load(inputs[f]);
      if (more["robot"] != all["robot"])
        throw fabrics::Error("'" + inputs[f] + "': recorded with robot '" + more["robot"].value("name", "?") + "', '" + inputs[0] +
                             "' with '" + all["robot"].value("name", "?") + "' (one robot per page)");
      const std::string tag = more.value("title", inputs[f]);
      for (auto& r : more["rollouts"]) {
        r["name"] = tag + ": " + r["name"].get<std::string>();
        all["rollouts"].push_back(r);
      }
    }
    if (!title.empty()) all["title"] = title;
    fabrics::write_file_atomic(out, viewer::html(viewer::load_three(three), all.dump()));
    std::fprintf(stderr, "fabrics-view: %zu rollouts -> %s\n", all["rollouts"].size(), out.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fabrics-view: %s\n", e.what());
    return 1;
  }
}
