/// \file
/// Minimal STL mesh reader (binary and ASCII) returning the vertices, for sphere generation.
#pragma once

#include <fabrics/core/types.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

namespace fabrics {

/// Vertices (3×V, in the mesh's own units) of the STL file \p path.
/// \throws Error if the file cannot be read, is truncated, or holds no vertex.
inline Eigen::Matrix3Xd read_stl_vertices(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("STL '" + path + "': cannot be opened");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<Eigen::Vector3d> v;
  bool binary = false;
  if (bytes.size() >= 84) {
    std::uint32_t count;
    std::memcpy(&count, bytes.data() + 80, 4);
    binary = bytes.size() == 84 + 50ull * count;
    if (binary) {
      v.reserve(3ull * count);
      for (std::uint32_t t = 0; t < count; ++t) {
        const char* p = bytes.data() + 84 + 50ull * t + 12;  // skip the normal
        for (int k = 0; k < 3; ++k) {
          float xyz[3];
          std::memcpy(xyz, p + 12 * k, 12);
          v.emplace_back(xyz[0], xyz[1], xyz[2]);
        }
      }
    }
  }
  if (!binary) {
    if (bytes.compare(0, 5, "solid") != 0) throw Error("STL '" + path + "': neither binary nor ASCII STL (truncated?)");
    std::istringstream ss(bytes);
    std::string word;
    while (ss >> word) {
      if (word != "vertex") continue;
      Eigen::Vector3d p;
      if (!(ss >> p.x() >> p.y() >> p.z())) throw Error("STL '" + path + "': malformed vertex");
      v.push_back(p);
    }
  }
  if (v.empty()) throw Error("STL '" + path + "': no vertices");
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = v[i];
  if (!out.allFinite()) throw Error("STL '" + path + "': non-finite vertex");
  return out;
}

}  // namespace fabrics
