// fabrics-model-gen: bakes a URDF (+ sphere sidecar) into a C++ header holding a compile-time
// RobotModel<N>, so a robot can be used without parsing anything at run time.
//
//   fabrics-model-gen --urdf robot.urdf --base base_link --tip tool0 [--dof 6] --function my_robot
//                     [--spheres spheres.yaml] [--joint-position NAME=VALUE ...]
//                     [--acceleration a1,...,aN] [--jerk j1,...,jN] [--neutral q1,...,qN]
//                     [--note "text"] [--data-root DIR] [--args-file FILE] --out my_robot.hpp
//
// --args-file reads further arguments from FILE, one per line ('#' starts a comment); relative
// --urdf/--spheres paths are taken relative to --data-root. The bundled include/fabrics/robots
// headers are this tool's output (see tools/models/*.args); a test regenerates and compares them.
#include <fabrics/io.hpp>
#include <fabrics/robot/urdf.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Args {
  std::string urdf, base, tip, function, spheres, out, data_root, note;
  int dof = 0;
  std::map<std::string, double> joint_positions;
  std::vector<double> acceleration, jerk, neutral;
};

std::vector<double> parse_list(const std::string& s, const std::string& flag) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    try {
      v.push_back(std::stod(tok));
    } catch (...) {
      throw fabrics::Error(flag + ": '" + tok + "' is not a number");
    }
  }
  return v;
}

void parse(std::vector<std::string> argv, Args& a) {
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argv.size()) throw fabrics::Error(k + " needs a value");
      return argv[++i];
    };
    if (k == "--urdf") a.urdf = value();
    else if (k == "--base") a.base = value();
    else if (k == "--tip") a.tip = value();
    else if (k == "--dof") a.dof = std::stoi(value());
    else if (k == "--function") a.function = value();
    else if (k == "--spheres") a.spheres = value();
    else if (k == "--out") a.out = value();
    else if (k == "--data-root") a.data_root = value();
    else if (k == "--note") a.note = value();
    else if (k == "--acceleration") a.acceleration = parse_list(value(), k);
    else if (k == "--jerk") a.jerk = parse_list(value(), k);
    else if (k == "--neutral") a.neutral = parse_list(value(), k);
    else if (k == "--joint-position") {
      const std::string v = value();
      const auto eq = v.find('=');
      if (eq == std::string::npos) throw fabrics::Error("--joint-position expects NAME=VALUE, got '" + v + "'");
      a.joint_positions[v.substr(0, eq)] = parse_list(v.substr(eq + 1), k).at(0);
    } else if (k == "--args-file") {
      std::ifstream in(value());
      if (!in) throw fabrics::Error("--args-file: cannot open '" + argv[i] + "'");
      std::vector<std::string> more;
      std::string line;
      while (std::getline(in, line)) {
        const auto hash = line.find('#');
        if (hash != std::string::npos) line = line.substr(0, hash);
        const auto b = line.find_first_not_of(" \t"), e = line.find_last_not_of(" \t\r");
        if (b == std::string::npos) continue;
        line = line.substr(b, e - b + 1);
        const auto sp = line.find(' ');
        if (sp == std::string::npos) {
          more.push_back(line);
        } else {
          more.push_back(line.substr(0, sp));
          more.push_back(line.substr(line.find_first_not_of(' ', sp)));
        }
      }
      Args sub = a;
      parse(more, sub);
      a = sub;
    } else {
      throw fabrics::Error("unknown argument '" + k + "' (see the comment at the top of tools/model_gen.cpp)");
    }
  }
}

std::string num(double v) {
  if (std::isinf(v)) return v > 0 ? "kInf" : "-kInf";  // continuous joints
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s(buf);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string vec3(const Eigen::Vector3d& v) { return "{" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "}"; }

std::string pose(const Eigen::Isometry3d& X) {
  std::string s = "internal::make_pose(" + vec3(X.translation()) + ", {";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s += num(X.linear()(r, c)) + (r == 2 && c == 2 ? "" : ", ");
  return s + "})";
}

std::string mat3(const Eigen::Matrix3d& M) {
  std::string s = "internal::make_mat3({";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s += num(M(r, c)) + (r == 2 && c == 2 ? "" : ", ");
  return s + "})";
}

std::string basename(const std::string& p) {
  const auto s = p.find_last_of('/');
  return s == std::string::npos ? p : p.substr(s + 1);
}

template <int N>
std::string vecN(const fabrics::Vec<N>& v) {
  std::string s = "internal::make_vec<" + std::to_string(N) + ">({";
  for (int i = 0; i < N; ++i) s += num(v[i]) + (i + 1 < N ? ", " : "");
  return s + "})";
}

/// \p p relative to --data-root (absolute paths and an empty root leave it as it is).
std::string resolved(const Args& a, const std::string& p) { return p.empty() || p[0] == '/' || a.data_root.empty() ? p : a.data_root + "/" + p; }

template <int N>
std::string generate(const Args& a) {
  auto resolve = [&](const std::string& p) { return resolved(a, p); };
  fabrics::UrdfOptions opt;
  opt.spheres_file = resolve(a.spheres);
  opt.fixed_joint_positions = a.joint_positions;
  fabrics::RobotModel<N> probe = fabrics::load_urdf<N>(resolve(a.urdf), a.base, a.tip, opt);
  auto per_joint = [&](const std::vector<double>& v, std::map<std::string, double>& out, const char* flag) {
    if (v.empty()) return;
    if (static_cast<int>(v.size()) != N) throw fabrics::Error(std::string(flag) + ": needs " + std::to_string(N) + " values");
    for (int i = 0; i < N; ++i) out[probe.joint_names[i]] = v[i];
  };
  per_joint(a.acceleration, opt.acceleration_limits, "--acceleration");
  per_joint(a.jerk, opt.jerk_limits, "--jerk");
  fabrics::RobotModel<N> m = fabrics::load_urdf<N>(resolve(a.urdf), a.base, a.tip, opt);
  if (!a.neutral.empty()) {
    if (static_cast<int>(a.neutral.size()) != N) throw fabrics::Error("--neutral: needs " + std::to_string(N) + " values");
    for (int i = 0; i < N; ++i) m.q_neutral[i] = a.neutral[i];
  }
  std::ostringstream o;
  o << "/// \\file\n/// Bundled compile-time model `robots::" << a.function << "()` (" << N << " DOF).\n"
    << "/// GENERATED by tools/model_gen.cpp (fabrics-model-gen) from " << basename(a.urdf);
  if (!a.spheres.empty()) o << " and " << basename(a.spheres);
  o << "; do not edit.\n";
  if (!a.note.empty()) o << "/// " << a.note << "\n";
  o << "/// Units: SI (m, rad, s, kg).\n#pragma once\n\n#include <fabrics/robots/model_data.hpp>\n\n"
    << "namespace fabrics::robots {\n\n"
    << "/// The " << m.name << " model: base '" << m.base_link << "', tip frame '" << m.frames[m.tip_frame].name << "'.\n"
    << "inline RobotModel<" << N << "> " << a.function << "() {\n"
    << "  [[maybe_unused]] constexpr double kInf = internal::kInf;\n  RobotModel<" << N << "> m;\n"
    << "  m.name = \"" << m.name << "\";\n  m.base_link = \"" << m.base_link << "\";\n";
  for (int i = 0; i < N; ++i) {
    o << "  m.joint_names[" << i << "] = \"" << m.joint_names[i] << "\";\n";
    o << "  m.link_names[" << i << "] = \"" << m.link_names[i] << "\";\n";
    o << "  m.joint_types[" << i << "] = JointType::"
      << (m.joint_types[i] == fabrics::JointType::kPrismatic ? "kPrismatic"
          : m.joint_types[i] == fabrics::JointType::kContinuous ? "kContinuous" : "kRevolute") << ";\n";
    o << "  m.joint_origins[" << i << "] = " << pose(m.joint_origins[i]) << ";\n";
    o << "  m.joint_axes[" << i << "] = Eigen::Vector3d" << vec3(m.joint_axes[i]) << ";\n";
    const fabrics::Inertia& in = m.link_inertias[i];
    o << "  m.link_inertias[" << i << "] = internal::make_inertia(" << num(in.mass) << ", " << vec3(in.com) << ", " << mat3(in.I_com) << ");\n";
  }
  o << "  m.base_inertia = internal::make_inertia(" << num(m.base_inertia.mass) << ", " << vec3(m.base_inertia.com) << ", "
    << mat3(m.base_inertia.I_com) << ");\n";
  o << "  m.q_min = " << vecN<N>(m.q_min) << ";\n  m.q_max = " << vecN<N>(m.q_max) << ";\n"
    << "  m.qd_max = " << vecN<N>(m.qd_max) << ";\n  m.qdd_max = " << vecN<N>(m.qdd_max) << ";\n"
    << "  m.qddd_max = " << vecN<N>(m.qddd_max) << ";\n  m.tau_max = " << vecN<N>(m.tau_max) << ";\n"
    << "  m.damping = " << vecN<N>(m.damping) << ";\n  m.friction = " << vecN<N>(m.friction) << ";\n"
    << "  m.q_neutral = " << vecN<N>(m.q_neutral) << ";\n"
    << "  m.gravity = Eigen::Vector3d" << vec3(m.gravity) << ";\n";
  o << "  m.frames = {\n";
  for (const fabrics::Frame& f : m.frames)
    o << "      {\"" << f.name << "\", " << f.link << ", " << pose(f.X_link_frame) << "},\n";
  o << "  };\n  m.tip_frame = " << m.tip_frame << ";\n  m.spheres = {\n";
  for (const fabrics::CollisionSphere& s : m.spheres)
    o << "      {" << s.link << ", Eigen::Vector3d" << vec3(s.center) << ", " << num(s.radius) << "},\n";
  // Self pairs are baked in (pruning needs a kinematics sweep, too slow for every construction).
  m.make_default_self_pairs(2);
  fabrics::prune_self_pairs(m, m.q_neutral, opt.self_pair_neutral_clearance);
  fabrics::prune_unreachable_self_pairs(m, opt.self_pair_samples, 0.1, 1);
  o << "  };\n  m.self_pairs = {";
  for (size_t k = 0; k < m.self_pairs.size(); ++k)
    o << (k % 12 == 0 ? "\n      " : " ") << "{" << m.self_pairs[k].first << ", " << m.self_pairs[k].second << "},";
  o << "\n  };\n  m.validate();\n  return m;\n}\n\n}  // namespace fabrics::robots\n";
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  try {
    Args a;
    parse(std::vector<std::string>(argv + 1, argv + argc), a);
    if (a.urdf.empty() || a.base.empty() || a.tip.empty() || a.function.empty() || a.out.empty())
      throw fabrics::Error("--urdf, --base, --tip, --function and --out are required");
    // --dof, when given, must match the chain; without it the chain's own count decides
    const int dof = a.dof ? a.dof : fabrics::urdf_chain_dof(resolved(a, a.urdf), a.base, a.tip);
    std::string text;
    if (dof == 6) text = generate<6>(a);
    else if (dof == 7) text = generate<7>(a);
    else throw fabrics::Error("the model must have 6 or 7 DOF (the DOFs instantiated by this tool), got " + std::to_string(dof));
    fabrics::write_file_atomic(a.out, text);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "fabrics-model-gen: " << e.what() << "\n";
    return 1;
  }
}
