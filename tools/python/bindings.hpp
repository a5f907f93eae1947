// The Python module's parts (one translation unit each, so 2 cores compile them side by side) and
// the helpers they share.
#pragma once

#include "convert.hpp"

#include <fabrics/robot/model.hpp>

#include <pybind11/stl.h>

#include <string>

namespace fabrics::python {

void bind_robot(py::module_& m);    ///< robots, URDF, kinematics, IK, world, obstacles, collision checks
void bind_control(py::module_& m);  ///< parameters, FabricState, FabricController, Simulator
void bind_eval(py::module_& m);     ///< problem sets, evaluation, trained policies

/// The Python class name of a DOF-templated type: "FabricController7".
inline std::string dof_name(const char* base, int n) { return std::string(base) + std::to_string(n); }

/// The frame index \p f names in \p model: None is the tip frame, a str a frame name, an int an index.
/// \throws fabrics::Error for an unknown frame, TypeError for another type.
template <int N>
int frame_arg(const RobotModel<N>& model, const py::handle& f) {
  if (f.is_none()) return model.tip_frame;
  if (py::isinstance<py::str>(f)) return model.frame_index(f.cast<std::string>());
  if (py::isinstance<py::int_>(f)) {
    const long i = f.cast<long>();
    if (i < 0 || i >= static_cast<long>(model.frames.size()))
      throw Error("RobotModel '" + model.name + "': no frame " + std::to_string(i) + " (it has " + std::to_string(model.frames.size()) + ")");
    return static_cast<int>(i);
  }
  throw py::type_error("frame: expected a frame name (str), a frame index (int) or None (the tip frame)");
}

/// A read/write property \p name of class \p c for the fixed-size vector \p member: reads give a
/// copy, writes are checked for shape and dtype.
template <class C, class Owner, int R>
void vector_property(py::class_<C>& c, const char* name, Eigen::Matrix<double, R, 1> Owner::*member, const char* doc) {
  const std::string what = std::string(py::str(c.attr("__name__"))) + "." + name;
  c.def_property(
      name, [member](const C& o) { return to_numpy(o.*member); },
      [member, what](C& o, py::handle v) { o.*member = vector<R>(v, what); }, doc);
}

}  // namespace fabrics::python
