// The Python module `fabrics` (pybind11): the controller, the simulator, the evaluator and trained
// policies from NumPy. Names follow the C++ API; DOF-templated types are bound for 6 and 7 joints
// as <Name>6 / <Name>7, and a factory of the C++ name picks the one that fits its model
// (fabrics.FabricController(fabrics.robots.panda()) is a FabricController7). Errors are
// fabrics.Error (a RuntimeError) with the C++ message; NumPy shape mistakes are ValueError, dtype
// mistakes TypeError, both naming the argument.
#include "bindings.hpp"

#include <fabrics/core/simd.hpp>
#include <fabrics/version.hpp>

#include <ppo/error.hpp>

PYBIND11_MODULE(fabrics, m) {
  namespace py = pybind11;
  m.doc() =
      "Geometric fabrics for manipulators: a provably stable, limit-respecting reactive controller (FabricController), "
      "robot models and kinematics, a world of primitive obstacles, an articulated-body Simulator, problem sets and "
      "their evaluation, and policies trained by the example trainer. SI units; poses are 4x4 NumPy arrays.";
  m.attr("__version__") = std::to_string(FABRICS_VERSION_MAJOR) + "." + std::to_string(FABRICS_VERSION_MINOR) + "." +
                          std::to_string(FABRICS_VERSION_PATCH);
  static py::exception<fabrics::Error> error(m, "Error", PyExc_RuntimeError);
  error.attr("__doc__") = "Raised for bad input to the library (the message names the file, field, joint or tensor at fault).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const fabrics::Error& e) {
      error(e.what());
    } catch (const ppo::Error& e) {
      error(e.what());
    }
  });
  m.def(
      "build_info",
      [] {
        py::dict d;
        d["isa"] = FABRICS_COMPILED_ISA;
        d["kernels"] = fabrics::simd_name(fabrics::simd_kernels());  // the fabric kernels' set on this CPU
#ifdef NDEBUG
        d["assertions"] = false;
#else
        d["assertions"] = true;
#endif
        d["compiler"] = __VERSION__;
        return d;
      },
      "How the module was built: 'isa' (the widest x86 vector extension it was compiled for), 'kernels' (the instruction set "
      "the fabric's pair kernels run on, on this CPU: a portable module dispatches to the widest it runs), 'assertions', 'compiler'.");
  fabrics::python::bind_robot(m);
  fabrics::python::bind_control(m);
  fabrics::python::bind_eval(m);
}
