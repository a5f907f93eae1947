/// \file
/// Collision spheres covering simple shapes: sphere, cylinder, box and point sets (mesh vertices).
/// Each function returns spheres in the shape's own frame that contain the whole shape (for a
/// point set: every point). Units: m.
#pragma once

#include <fabrics/core/types.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace fabrics {

/// A sphere (centre, radius) in some frame.
using Sphere = std::pair<Eigen::Vector3d, double>;

/// Spheres covering a cylinder of \p radius and \p length along z, centred at the origin:
/// centres on the axis with spacing s ≤ radius, each of radius √(r² + (s/2)²).
inline std::vector<Sphere> cover_cylinder(double radius, double length) {
  const int n = std::max(1, static_cast<int>(std::ceil(length / radius)) + 1);
  const double s = n > 1 ? length / (n - 1) : 0.0;
  const double r = std::sqrt(radius * radius + 0.25 * s * s);
  std::vector<Sphere> out;
  for (int i = 0; i < n; ++i) out.emplace_back(Eigen::Vector3d(0, 0, -0.5 * length + i * s), r);
  return out;
}

/// Spheres covering a box of full side lengths \p size centred at the origin: a grid of cells no
/// longer than the smallest side, each cell inside the sphere through its corners.
inline std::vector<Sphere> cover_box(const Eigen::Vector3d& size) {
  const double a = std::max(size.minCoeff(), 1e-6);
  Eigen::Vector3i n;
  Eigen::Vector3d cell;
  for (int k = 0; k < 3; ++k) {
    n[k] = std::max(1, static_cast<int>(std::ceil(size[k] / a - 1e-9)));
    cell[k] = size[k] / n[k];
  }
  const double r = 0.5 * cell.norm();
  std::vector<Sphere> out;
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k)
        out.emplace_back(Eigen::Vector3d((i + 0.5) * cell[0], (j + 0.5) * cell[1], (k + 0.5) * cell[2]) - 0.5 * size, r);
  return out;
}

/// Spheres containing every point of \p pts (3×P): the points are cut into slabs along their
/// principal axis, each slab no thicker than its cross-section; one sphere per non-empty slab,
/// centred at the slab's bounding-box centre, radius = farthest point.
inline std::vector<Sphere> cover_points(const Eigen::Matrix3Xd& pts) {
  std::vector<Sphere> out;
  if (pts.cols() == 0) return out;
  const Eigen::Vector3d mean = pts.rowwise().mean();
  const Eigen::Matrix3Xd c = pts.colwise() - mean;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c * c.transpose());
  const Eigen::Vector3d axis = es.eigenvectors().col(2);  // largest spread
  const Eigen::RowVectorXd t = axis.transpose() * c;
  const double lo = t.minCoeff(), hi = t.maxCoeff();
  const Eigen::Matrix3Xd across = c - axis * t;
  const double width = std::max(2.0 * across.colwise().norm().maxCoeff(), 1e-6);
  const int slabs = std::max(1, static_cast<int>(std::ceil((hi - lo) / width)));
  const double step = (hi - lo) / slabs + 1e-12;
  for (int s = 0; s < slabs; ++s) {
    Eigen::Vector3d bmin = Eigen::Vector3d::Constant(1e300), bmax = Eigen::Vector3d::Constant(-1e300);
    bool any = false;
    for (Eigen::Index i = 0; i < pts.cols(); ++i) {
      const int slab = std::min(slabs - 1, static_cast<int>((t[i] - lo) / step));
      if (slab != s) continue;
      any = true;
      bmin = bmin.cwiseMin(pts.col(i));
      bmax = bmax.cwiseMax(pts.col(i));
    }
    if (!any) continue;
    const Eigen::Vector3d centre = 0.5 * (bmin + bmax);
    double r = 0;
    for (Eigen::Index i = 0; i < pts.cols(); ++i) {
      const int slab = std::min(slabs - 1, static_cast<int>((t[i] - lo) / step));
      if (slab == s) r = std::max(r, (pts.col(i) - centre).norm());
    }
    out.emplace_back(centre, std::max(r, 1e-4));
  }
  return out;
}

}  // namespace fabrics
