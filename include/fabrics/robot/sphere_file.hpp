/// \file
/// Reader of collision-sphere sidecar files (a small YAML subset, the layout robofin uses):
/// \code
///   # comments and other top-level keys (source:, note:, self_collision_spheres:) are ignored
///   collision_spheres:
///     panda_link1:              # a link name of the URDF (moving or folded-in fixed link)
///     - center: [0.0, -0.08, 0.0]   # in that link's frame, metres
///       radius: 0.06                # metres, > 0
/// \endcode
/// Errors name the file and line. Units: m.
#pragma once

#include <fabrics/core/types.hpp>

#include <Eigen/Core>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fabrics {

/// One sphere of a sidecar file, attached to a link by name.
struct NamedSphere {
  std::string link;         ///< link name
  Eigen::Vector3d center;   ///< centre in the link frame (m)
  double radius = 0.0;      ///< m
};

namespace internal {
inline std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}
inline double parse_number(const std::string& text, const std::string& where) {
  const std::string t = trim(text);
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v)) throw Error(where + ": expected a number, got '" + t + "'");
  return v;
}
}  // namespace internal

/// Reads the spheres of \p path. \throws Error naming the file and line of any malformed entry,
/// or if the file cannot be read or holds no collision_spheres section.
inline std::vector<NamedSphere> read_sphere_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("sphere file '" + path + "': cannot be opened");
  std::vector<NamedSphere> out;
  std::string line, link;
  bool in_section = false, found = false, open = false, has_center = false, has_radius = false;
  NamedSphere cur;
  int lineno = 0, open_line = 0;
  auto where = [&](int l) { return "sphere file '" + path + "' line " + std::to_string(l); };
  auto close = [&]() {
    if (!open) return;
    if (!has_center || !has_radius) throw Error(where(open_line) + ": sphere needs both center and radius");
    if (!(cur.radius > 0)) throw Error(where(open_line) + ": radius must be positive");
    out.push_back(cur);
    open = has_center = has_radius = false;
  };
  while (std::getline(in, line)) {
    ++lineno;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    if (internal::trim(line).empty()) continue;
    const size_t indent = line.find_first_not_of(' ');
    std::string body = internal::trim(line);
    if (indent == 0) {  // top-level key
      close();
      in_section = body == "collision_spheres:";
      found |= in_section;
      continue;
    }
    if (!in_section) continue;
    bool item = false;
    if (body.rfind("- ", 0) == 0) {
      close();
      item = open = true;
      open_line = lineno;
      cur = NamedSphere{link, Eigen::Vector3d::Zero(), 0.0};
      body = internal::trim(body.substr(2));
    }
    const auto colon = body.find(':');
    if (colon == std::string::npos) throw Error(where(lineno) + ": expected 'key: value'");
    const std::string key = internal::trim(body.substr(0, colon)), value = internal::trim(body.substr(colon + 1));
    if (!item && value.empty()) {  // a link name
      close();
      link = key;
      continue;
    }
    if (!open) throw Error(where(lineno) + ": '" + key + "' outside a '- ' sphere entry");
    if (link.empty()) throw Error(where(lineno) + ": sphere before any link name");
    if (key == "center") {
      if (value.size() < 2 || value.front() != '[' || value.back() != ']')
        throw Error(where(lineno) + ": center must be written [x, y, z]");
      std::stringstream ss(value.substr(1, value.size() - 2));
      std::string tok;
      int k = 0;
      while (std::getline(ss, tok, ',')) {
        if (k >= 3) throw Error(where(lineno) + ": center must have 3 numbers");
        cur.center[k++] = internal::parse_number(tok, where(lineno));
      }
      if (k != 3) throw Error(where(lineno) + ": center must have 3 numbers");
      has_center = true;
    } else if (key == "radius") {
      cur.radius = internal::parse_number(value, where(lineno));
      has_radius = true;
    } else {
      throw Error(where(lineno) + ": unknown key '" + key + "' (expected center or radius)");
    }
  }
  close();
  if (!found) throw Error("sphere file '" + path + "': no 'collision_spheres:' section");
  return out;
}

}  // namespace fabrics
