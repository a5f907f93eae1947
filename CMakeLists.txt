cmake_minimum_required(VERSION 3.22)
project(fabrics VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only geometric fabrics and PPO for manipulator motion generation")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(FABRICS_TOP_LEVEL ON)
else()
  set(FABRICS_TOP_LEVEL OFF)
endif()
option(FABRICS_BUILD_TESTS "Build the Catch2 tests" ${FABRICS_TOP_LEVEL})
option(FABRICS_BUILD_BENCH "Build the Google Benchmark benchmarks" ${FABRICS_TOP_LEVEL})
option(FABRICS_BUILD_EXAMPLES "Build the examples" ${FABRICS_TOP_LEVEL})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(ccd REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(urdfdom REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

# fabrics::core — spec algebra, energies, geometries, potentials (Eigen only).
add_library(fabrics_core INTERFACE)
add_library(fabrics::core ALIAS fabrics_core)
set_target_properties(fabrics_core PROPERTIES EXPORT_NAME core)
target_include_directories(fabrics_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fabrics_core INTERFACE Eigen3::Eigen)
target_compile_features(fabrics_core INTERFACE cxx_std_17)

# fabrics::fabrics — everything: core + robots, world (FCL/libccd), URDF loading (urdfdom),
# simulator and problem sets (nlohmann_json).
add_library(fabrics_fabrics INTERFACE)
add_library(fabrics::fabrics ALIAS fabrics_fabrics)
set_target_properties(fabrics_fabrics PROPERTIES EXPORT_NAME fabrics)
target_link_libraries(fabrics_fabrics INTERFACE fabrics_core fcl ccd urdfdom::urdfdom_model nlohmann_json::nlohmann_json)
target_compile_features(fabrics_fabrics INTERFACE cxx_std_17)

# ASan + UBSan for every target of the build (the sanitize preset): the tests, the tools they drive
# and fabrics::instantiations alike, so no code a test runs is left uninstrumented.
option(FABRICS_SANITIZE "Build every target with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
if(FABRICS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# fabrics::instantiations — the faster way to consume the library (README "Compile time"): the heavy
# templates (controller, evaluation, kinematics, dynamics, IK, URDF loading, collision checks,
# simulator) compiled once for N = 6 and N = 7 (fabrics/instantiate.hpp). Linking it defines
# FABRICS_EXTERN_TEMPLATES, so the headers declare those instantiations `extern template` and a
# translation unit that includes them no longer compiles them. Header-only fabrics::fabrics stays
# the default and stays fully supported. The sources are one line each, written here so the top
# level keeps the layout of the brief.
# FABRICS_NATIVE — this machine's pace: the benchmarks, examples, trainer and tools, and the
# fabrics::instantiations they link, are compiled with -march=native (AVX2/FMA or AVX-512 where the
# machine has them). Such a build runs only on machines like this one: measure with it, do not
# install or ship it. The INTERFACE targets never add the flag, and the headers give every
# instruction set the same types and constants (ISA-dependent kernels live in ISA-named
# namespaces). bench_controller_native, bench_ppo_native and bench_trainer_native are built
# native in any case, beside their portable twins.
option(FABRICS_NATIVE "Build the project's benchmarks, examples, trainer, tools and instantiations with -march=native" OFF)
option(FABRICS_BUILD_INSTANTIATIONS "Build the compiled fabrics::instantiations target" ON)
if(FABRICS_BUILD_INSTANTIATIONS)
  set(FABRICS_INSTANTIATION_SOURCES "")
  foreach(dof 6 7)
    foreach(part ROBOT CONTROLLER)  # two files per DOF: 2 cores compile them side by side
      string(TOLOWER ${part} name)
      set(src ${CMAKE_CURRENT_BINARY_DIR}/instantiations/${name}_${dof}.cpp)
      file(CONFIGURE OUTPUT ${src} CONTENT "// Written by fabrics' CMakeLists.txt.\n#include <fabrics/instantiate.hpp>\nFABRICS_INSTANTIATE_${part}(${dof})\n")
      list(APPEND FABRICS_INSTANTIATION_SOURCES ${src})
    endforeach()
  endforeach()
  # ...and one file for the non-template functions the headers only declare when it is used.
  set(src ${CMAKE_CURRENT_BINARY_DIR}/instantiations/compiled.cpp)
  file(CONFIGURE OUTPUT ${src} CONTENT "// Written by fabrics' CMakeLists.txt.\n#include <fabrics/compiled.hpp>\n")
  list(APPEND FABRICS_INSTANTIATION_SOURCES ${src})
  add_library(fabrics_instantiations STATIC ${FABRICS_INSTANTIATION_SOURCES})
  add_library(fabrics::instantiations ALIAS fabrics_instantiations)
  set_target_properties(fabrics_instantiations PROPERTIES EXPORT_NAME instantiations POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(fabrics_instantiations PUBLIC fabrics_fabrics)
  target_compile_definitions(fabrics_instantiations PUBLIC FABRICS_EXTERN_TEMPLATES)
  set(FABRICS_INSTANTIATION_TARGETS fabrics_instantiations)
  if(FABRICS_NATIVE)  # the project's own binaries link it: built for this machine with them
    target_compile_options(fabrics_instantiations PRIVATE -march=native)
  endif()
  set(FABRICS_LIB fabrics::instantiations)  # what the project's own tests, tools and examples link
else()
  set(FABRICS_LIB fabrics::fabrics)
endif()

# fabrics_planner — sampling planners beside the fabric (README "A planner beside the fabric"):
# plan_joint_path (fabrics/plan/ompl_planner.hpp: OMPL's AIT* and RRT-Connect over the project's
# own collision model) compiled once for N = 6 and 7, where OMPL is found (Debian libompl-dev,
# which tools/install_deps.sh installs). Optional: the header-only library never needs OMPL, and
# without it fabrics-eval's --planner says it is not built and the planner tests are not built.
# Its users include only fabrics/plan/path.hpp (OMPL- and Boost-free), which declares the function.
option(FABRICS_WITH_OMPL "Build the OMPL planners (fabrics_planner) where OMPL is found" ON)
set(FABRICS_HAVE_OMPL OFF)
if(FABRICS_WITH_OMPL)
  find_package(ompl QUIET)
endif()
if(OMPL_FOUND)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/planner/planner.cpp)
  file(CONFIGURE OUTPUT ${src} CONTENT "// Written by fabrics' CMakeLists.txt.\n#include <fabrics/plan/ompl_planner.hpp>\nnamespace fabrics {\n\
template PlanResult<6> plan_joint_path<6>(const RobotModel<6>&, const World&, const Vec<6>&, const std::vector<double>&, const Eigen::Isometry3d&, int, const PlannerOptions&);\n\
template PlanResult<7> plan_joint_path<7>(const RobotModel<7>&, const World&, const Vec<7>&, const std::vector<double>&, const Eigen::Isometry3d&, int, const PlannerOptions&);\n}\n")
  add_library(fabrics_planner STATIC ${src})
  target_include_directories(fabrics_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
  # libompl itself: it links its Boost libraries (Debian's OMPL_LIBRARIES also names their
  # development .so files, which libompl-dev does not install)
  list(GET OMPL_LIBRARIES 0 FABRICS_OMPL_LIBRARY)
  target_link_libraries(fabrics_planner PUBLIC ${FABRICS_LIB} ${FABRICS_OMPL_LIBRARY})
  target_compile_definitions(fabrics_planner PUBLIC FABRICS_HAVE_OMPL)
  set(FABRICS_HAVE_OMPL ON)
  message(STATUS "fabrics: OMPL ${OMPL_VERSION} found: fabrics_planner (AIT*, RRT-Connect)")
else()
  message(STATUS "fabrics: OMPL not found: no planners (install libompl-dev; tools/install_deps.sh does)")
endif()

# fabrics::ppo — header-only PPO (Eigen and std::thread only; knows nothing of fabrics).
add_library(fabrics_ppo INTERFACE)
add_library(fabrics::ppo ALIAS fabrics_ppo)
set_target_properties(fabrics_ppo PROPERTIES EXPORT_NAME ppo)
target_include_directories(fabrics_ppo INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fabrics_ppo INTERFACE Eigen3::Eigen Threads::Threads)
target_compile_features(fabrics_ppo INTERFACE cxx_std_17)

# fabrics::ppo_mpi — data-parallel PPO over MPI (ppo/mpi.hpp); only where MPI is found
# (Debian: libopenmpi-dev openmpi-bin). The core ppo target stays dependency-free.
option(FABRICS_WITH_MPI "Build the MPI layer of ppo where MPI is found" ON)
set(FABRICS_MPI_DEPENDENCY "")
if(FABRICS_WITH_MPI)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(MPI_CXX_FOUND)
  add_library(fabrics_ppo_mpi INTERFACE)
  add_library(fabrics::ppo_mpi ALIAS fabrics_ppo_mpi)
  set_target_properties(fabrics_ppo_mpi PROPERTIES EXPORT_NAME ppo_mpi)
  target_link_libraries(fabrics_ppo_mpi INTERFACE fabrics_ppo MPI::MPI_CXX)
  set(FABRICS_MPI_DEPENDENCY "find_dependency(MPI COMPONENTS CXX)")
  set(FABRICS_MPI_TARGETS fabrics_ppo_mpi)
  message(STATUS "fabrics: MPI ${MPI_CXX_VERSION} found: fabrics::ppo_mpi")
else()
  message(STATUS "fabrics: MPI not found: no fabrics::ppo_mpi (install libopenmpi-dev openmpi-bin)")
endif()

# trainer_core — the example trainer's compiled part (examples/trainer): its environment
# (FabricEnv<6>, FabricEnv<7>), configuration, networks and policy evaluation, compiled once for
# the trainer, fabrics-eval --policy, the Python module and the tests that link it, instead of in
# each of their translation units. Not installed (the trainer is an example, not the library).
# Part of `all` in the project's own builds (top level, or with tests or examples), so it compiles
# early, beside the other libraries, instead of last before the trainer tests; left out of `all`
# where the project is a subdirectory of another.
if(FABRICS_TOP_LEVEL OR FABRICS_BUILD_TESTS OR FABRICS_BUILD_EXAMPLES)
  set(FABRICS_TRAINER_CORE_ALL "")
else()
  set(FABRICS_TRAINER_CORE_ALL EXCLUDE_FROM_ALL)
endif()
add_library(trainer_core STATIC ${FABRICS_TRAINER_CORE_ALL} examples/trainer/fabric_env.cpp examples/trainer/config.cpp)
set_target_properties(trainer_core PROPERTIES POSITION_INDEPENDENT_CODE ON)  # the Python module links it
target_link_libraries(trainer_core PUBLIC ${FABRICS_LIB} fabrics::ppo Threads::Threads)
if(FABRICS_NATIVE)  # as fabrics::instantiations: the binaries that link it are built native
  target_compile_options(trainer_core PRIVATE -march=native)
endif()

# Install + export: find_package(fabrics CONFIG REQUIRED) from another project.
install(DIRECTORY include/fabrics include/ppo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT fabrics)
install(TARGETS fabrics_core fabrics_fabrics fabrics_ppo ${FABRICS_MPI_TARGETS} ${FABRICS_INSTANTIATION_TARGETS} EXPORT fabricsTargets
        COMPONENT fabrics)
set(FABRICS_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/fabrics)
install(EXPORT fabricsTargets NAMESPACE fabrics:: DESTINATION ${FABRICS_CMAKE_DIR} COMPONENT fabrics)
# The config template is written here, so the top level keeps exactly the layout of the brief.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/fabricsConfig.cmake.in [=[
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.4 NO_MODULE)
find_dependency(ccd)
find_dependency(fcl 0.7)
find_dependency(urdfdom)
find_dependency(Threads)
find_dependency(nlohmann_json 3.10)
@FABRICS_MPI_DEPENDENCY@
include("${CMAKE_CURRENT_LIST_DIR}/fabricsTargets.cmake")
check_required_components(fabrics)
]=])
configure_package_config_file(${CMAKE_CURRENT_BINARY_DIR}/fabricsConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/fabricsConfig.cmake INSTALL_DESTINATION ${FABRICS_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/fabricsConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fabricsConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/fabricsConfigVersion.cmake
        DESTINATION ${FABRICS_CMAKE_DIR} COMPONENT fabrics)

option(FABRICS_BUILD_TOOLS "Build the command-line tools" ${FABRICS_TOP_LEVEL})
# A sanitized build (FABRICS_SANITIZE) is the sanitized test suite: the test executables only. The
# tools, the examples and the tests that drive them (tools.*, models.regenerate_*, packaging) are
# the plain build's.
if((FABRICS_BUILD_TOOLS OR FABRICS_BUILD_TESTS) AND NOT FABRICS_SANITIZE)
  add_subdirectory(tools)
endif()
# The Python module `fabrics` (tools/python; README "Python"), where Python and pybind11 are found.
option(FABRICS_BUILD_PYTHON "Build the Python module where python3-dev and pybind11-dev are found" ${FABRICS_TOP_LEVEL})
set(FABRICS_HAVE_PYTHON OFF)
if(FABRICS_BUILD_PYTHON AND NOT FABRICS_SANITIZE)
  add_subdirectory(tools/python)
endif()
if(FABRICS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()
if(FABRICS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(FABRICS_BUILD_EXAMPLES AND NOT FABRICS_SANITIZE)
  add_subdirectory(examples)
endif()
