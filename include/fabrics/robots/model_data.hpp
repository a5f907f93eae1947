/// \file
/// Small constructors used by the generated model headers (include/fabrics/robots/*.hpp).
#pragma once

#include <fabrics/robot/model.hpp>

#include <initializer_list>
#include <limits>

namespace fabrics::internal {

/// +∞, for the position limits of continuous joints.
inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// A pose from a translation and a row-major rotation matrix.
inline Eigen::Isometry3d make_pose(std::initializer_list<double> t, std::initializer_list<double> r) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  auto it = t.begin();
  for (int k = 0; k < 3; ++k) X.translation()[k] = *it++;
  it = r.begin();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) X.linear()(a, b) = *it++;
  return X;
}

/// A 3×3 matrix from row-major values.
inline Eigen::Matrix3d make_mat3(std::initializer_list<double> r) {
  Eigen::Matrix3d M;
  auto it = r.begin();
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) M(a, b) = *it++;
  return M;
}

/// A Vec<N> from values.
template <int N>
Vec<N> make_vec(std::initializer_list<double> v) {
  Vec<N> out;
  auto it = v.begin();
  for (int i = 0; i < N; ++i) out[i] = *it++;
  return out;
}

/// Mass properties from mass (kg), com (m, link frame) and inertia about the com (kg·m²).
inline Inertia make_inertia(double mass, std::initializer_list<double> com, const Eigen::Matrix3d& I) {
  Inertia in;
  in.mass = mass;
  auto it = com.begin();
  for (int k = 0; k < 3; ++k) in.com[k] = *it++;
  in.I_com = I;
  return in;
}

}  // namespace fabrics::internal
