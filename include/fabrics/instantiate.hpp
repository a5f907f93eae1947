/// \file
/// Explicit instantiation of the library's heavy templates for one DOF: the faster of the two ways
/// to consume fabrics (README "Compile time").
///
/// Header-only (the default): every translation unit that steps a FabricController<7> compiles the
/// fabric tree, the limiter, kinematics, dynamics, collision checks and the URDF loader itself.
///
/// With the compiled target `fabrics::instantiations` (CMake), those bodies are compiled once, into
/// the library, for N = 6 and N = 7: the target defines FABRICS_EXTERN_TEMPLATES for its users, and
/// each heavy header then declares its instantiations `extern template` (the FABRICS_*_TEMPLATES
/// lists at the end of control/limits.hpp, controller.hpp, sim/simulator.hpp, sim/evaluation.hpp, world/collision.hpp,
/// robot/kinematics.hpp, robot/dynamics.hpp, robot/ik.hpp and robot/urdf.hpp), so including the
/// headers no longer instantiates them. Members that the lists cover are defined outside their
/// class (in-class bodies are implicitly inline, and `extern template` does not stop those).
/// Members whose definitions need a third-party header (CollisionChecker's, FCL) live in a
/// `*_impl.hpp` that their header includes only in header-only use; this header includes them.
/// The heavy non-template functions (FABRICS_COMPILED: the URDF parse, the problem-set JSON) are
/// compiled once in the library from fabrics/compiled.hpp.
///
/// A project with another DOF can instantiate it the same way in one file of its own:
/// \code
///   #include <fabrics/instantiate.hpp>
///   FABRICS_INSTANTIATE(5)
/// \endcode
/// (its other files then see the templates as ordinary header-only code, or declare them with
/// FABRICS_DECLARE_INSTANTIATED(5) after including the headers to skip compiling them).
#pragma once

#include <fabrics/fabrics.hpp>
#include <fabrics/world/collision_impl.hpp>  // the members FABRICS_EXTERN_TEMPLATES keeps out of collision.hpp

/// The controller's and the evaluation's instantiations for DOF \p N (`EXTERN`: `extern` or empty).
#define FABRICS_CONTROLLER_PART_TEMPLATES(EXTERN, N) \
  FABRICS_LIMITS_TEMPLATES(EXTERN, N)                \
  FABRICS_CONTROLLER_TEMPLATES(EXTERN, N)            \
  FABRICS_EVALUATION_TEMPLATES(EXTERN, N)
/// Kinematics', dynamics', IK's, URDF loading's, the collision checks' and the simulator's
/// instantiations for DOF \p N (`EXTERN`: `extern` or empty).
#define FABRICS_ROBOT_PART_TEMPLATES(EXTERN, N) \
  FABRICS_KINEMATICS_TEMPLATES(EXTERN, N)       \
  FABRICS_DYNAMICS_TEMPLATES(EXTERN, N)         \
  FABRICS_IK_TEMPLATES(EXTERN, N)               \
  FABRICS_URDF_TEMPLATES(EXTERN, N)             \
  FABRICS_COLLISION_TEMPLATES(EXTERN, N)        \
  FABRICS_SIMULATOR_TEMPLATES(EXTERN, N)

/// Explicit instantiation definitions of the controller and the evaluation for DOF \p N.
#define FABRICS_INSTANTIATE_CONTROLLER(N) \
  namespace fabrics {                      \
  FABRICS_CONTROLLER_PART_TEMPLATES(, N)   \
  }
/// Explicit instantiation definitions of kinematics, dynamics, IK, URDF loading, collision checks
/// and the simulator for DOF \p N.
#define FABRICS_INSTANTIATE_ROBOT(N) \
  namespace fabrics {                 \
  FABRICS_ROBOT_PART_TEMPLATES(, N)   \
  }
/// Every explicit instantiation definition for DOF \p N (one translation unit per project and N).
#define FABRICS_INSTANTIATE(N)     \
  FABRICS_INSTANTIATE_ROBOT(N)     \
  FABRICS_INSTANTIATE_CONTROLLER(N)
/// Every explicit instantiation declaration for DOF \p N: the templates are compiled elsewhere
/// (where FABRICS_INSTANTIATE(N) is).
#define FABRICS_DECLARE_INSTANTIATED(N)        \
  namespace fabrics {                           \
  FABRICS_ROBOT_PART_TEMPLATES(extern, N)       \
  FABRICS_CONTROLLER_PART_TEMPLATES(extern, N)  \
  }
