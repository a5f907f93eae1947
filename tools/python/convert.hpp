// Conversions between NumPy and Eigen for the Python module, with the errors a Python user reads:
// a wrong shape is a ValueError naming the argument, the shape expected and the shape given; an
// array of something other than real numbers (strings, booleans, complex, objects) is a TypeError.
// Real dtypes other than float64 (float32, integers) are converted; nothing else is guessed.
#pragma once

#include <fabrics/core/types.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Geometry>

#include <cstring>
#include <string>

namespace fabrics::python {

namespace py = pybind11;

/// A C-ordered float64 array.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// "(7,)", "(4, 4)", ...: NumPy's spelling of \p a's shape.
inline std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// \p h as a float64 array. \throws TypeError naming \p what if it holds anything but real numbers.
inline Array real_array(py::handle h, const std::string& what) {
  py::array a = py::array::ensure(h);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(what + ": expected an array of real numbers, got " + std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(what + ": expected real numbers (a float or integer dtype), got dtype " + std::string(py::str(a.dtype())));
  return Array::ensure(a);
}

/// \p h as a vector of R values (R = Eigen::Dynamic: any length). \throws ValueError on another shape.
template <int R>
Eigen::Matrix<double, R, 1> vector(py::handle h, const std::string& what) {
  const Array a = real_array(h, what);
  if (a.ndim() != 1 || (R != Eigen::Dynamic && a.shape(0) != R))
    throw py::value_error(what + ": expected shape (" + (R == Eigen::Dynamic ? std::string("n") : std::to_string(R)) + ",), got " + shape_of(a));
  Eigen::Matrix<double, R, 1> v(a.shape(0));
  if (a.shape(0) > 0) std::memcpy(v.data(), a.data(), sizeof(double) * static_cast<std::size_t>(a.shape(0)));
  return v;
}

/// \p h as an R×C matrix (row-major in NumPy, as printed). \throws ValueError on another shape.
template <int R, int C>
Eigen::Matrix<double, R, C> matrix(py::handle h, const std::string& what) {
  const Array a = real_array(h, what);
  if (a.ndim() != 2 || a.shape(0) != R || a.shape(1) != C)
    throw py::value_error(what + ": expected shape (" + std::to_string(R) + ", " + std::to_string(C) + "), got " + shape_of(a));
  Eigen::Matrix<double, R, C> m;
  const double* p = a.data();
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = p[i * C + j];
  return m;
}

/// \p h as a rigid pose: a 4×4 homogeneous matrix [R p; 0 0 0 1]. \throws ValueError on another
/// shape or bottom row (whether R is a rotation is for the function it is passed to, which says so
/// in a fabrics.Error).
inline Eigen::Isometry3d pose(py::handle h, const std::string& what) {
  const Eigen::Matrix4d m = matrix<4, 4>(h, what);
  if (!(m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).isZero(1e-12))
    throw py::value_error(what + ": the bottom row of a 4x4 pose must be [0, 0, 0, 1]");
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.matrix() = m;
  return X;
}

/// A new NumPy array holding a copy of \p m (row-major, as NumPy prints it).
template <class Derived>
py::array_t<double> to_numpy(const Eigen::MatrixBase<Derived>& m) {
  const Eigen::Index r = m.rows(), c = m.cols();
  if (c == 1) {
    py::array_t<double> out(r);
    for (Eigen::Index i = 0; i < r; ++i) out.mutable_data()[i] = m(i, 0);
    return out;
  }
  py::array_t<double> out({r, c});
  double* p = out.mutable_data();
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index j = 0; j < c; ++j) p[i * c + j] = m(i, j);
  return out;
}

/// \p X as a new 4×4 NumPy array.
inline py::array_t<double> to_numpy(const Eigen::Isometry3d& X) { return to_numpy(X.matrix()); }

/// A writable NumPy view of the \p n doubles at \p data, keeping \p owner (the Python object that
/// holds them) alive: no copy.
inline py::array_t<double> view(double* data, py::ssize_t n, py::handle owner) { return py::array_t<double>({n}, {sizeof(double)}, data, owner); }

}  // namespace fabrics::python
