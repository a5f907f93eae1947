find_package(Catch2 2.13 REQUIRED)
include(Catch)

# Warnings on every test executable. Under FABRICS_SANITIZE (top-level CMakeLists.txt; the sanitize
# preset) every target of the build is compiled with ASan + UBSan, and any report aborts the test.
# FABRICS_UNITY_TESTS (default ON): the sources of each test executable compile as one translation
# unit (CMake's unity build), so the headers are parsed and their inline code instantiated and
# optimised once per executable, not once per file. Turn it off while iterating on one test file.
option(FABRICS_UNITY_TESTS "Compile each test executable as one translation unit" ON)
function(fabrics_test_target target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  if(FABRICS_UNITY_TESTS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE BATCH UNITY_BUILD_BATCH_SIZE 0)
  endif()
endfunction()

# Catch2's main, compiled once for every suite (plain: it is Catch2's code, and under the sanitizers it
# took 2–4 minutes per copy).
add_library(fabrics_catch_main OBJECT main.cpp)
target_link_libraries(fabrics_catch_main PRIVATE Catch2::Catch2)
set_property(TARGET fabrics_catch_main PROPERTY COMPILE_OPTIONS "")  # no sanitizer flags: Catch2's own code

# One executable for the core: heavy templates instantiated once per test binary.
add_executable(fabrics_core_tests $<TARGET_OBJECTS:fabrics_catch_main> test_core_spec.cpp test_core_terms.cpp test_core_fabric.cpp
                                  test_instantiations.cpp)
target_link_libraries(fabrics_core_tests PRIVATE fabrics::core Catch2::Catch2)
# Eigen's malloc guard armed and its assertions throwing, in every TU of the binary (see eigen_config.hpp).
target_compile_options(fabrics_core_tests PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
fabrics_test_target(fabrics_core_tests)
# Every discovered test runs with --warn NoTests: a ctest name that matches no Catch2 case fails
# instead of passing with nothing run (catch_discover_tests splits names at ';', so a case whose
# name held one never ran under ctest until 2026-12-20; no name may hold one).
catch_discover_tests(fabrics_core_tests EXTRA_ARGS --warn NoTests)

# The tests that drive the command-line tools, the examples or an installed package are the plain
# build's: `if(NOT FABRICS_SANITIZE)` below (a sanitized build is the suite of the test executables).

# Packaging: install this build into a temporary prefix, then build and run a consumer project against it.
if(NOT FABRICS_SANITIZE)
  add_test(NAME packaging.find_package_consumer
           COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/packaging
                   -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/packaging -DWITH_INSTANTIATIONS=${FABRICS_BUILD_INSTANTIATIONS}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/packaging/run.cmake)
  set_tests_properties(packaging.find_package_consumer PROPERTIES TIMEOUT 600)
endif()

# Robot models, kinematics, dynamics, URDF loading (FCL and urdfdom through fabrics::fabrics). The
# project's own executables link FABRICS_LIB: fabrics::instantiations (or fabrics::fabrics without it).
add_executable(fabrics_robot_tests $<TARGET_OBJECTS:fabrics_catch_main> test_robot_kinematics.cpp test_robot_dynamics.cpp test_robot_models.cpp)
target_link_libraries(fabrics_robot_tests PRIVATE ${FABRICS_LIB} Catch2::Catch2)
target_compile_options(fabrics_robot_tests PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
fabrics_test_target(fabrics_robot_tests)
# Third-party robot data is read from ../shared/data (never copied into the tree); tests tagged
# [data] need it and are left out, with a warning, where it is absent.
set(FABRICS_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Folder of the shared third-party robot data")
target_compile_definitions(fabrics_robot_tests PRIVATE FABRICS_SHARED_DATA="${FABRICS_DATA_DIR}" FABRICS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(EXISTS "${FABRICS_DATA_DIR}/robots/panda")
  catch_discover_tests(fabrics_robot_tests EXTRA_ARGS --warn NoTests)
else()
  message(WARNING "FABRICS_DATA_DIR=${FABRICS_DATA_DIR} not found: the [data] tests and the Panda regeneration test are not run")
  catch_discover_tests(fabrics_robot_tests TEST_SPEC "~[data]" EXTRA_ARGS --warn NoTests)
endif()

# The bundled model headers are fabrics-model-gen's output: regenerate them and compare.
if(NOT FABRICS_SANITIZE)
set(regenerated ur5e)
if(EXISTS "${FABRICS_DATA_DIR}/robots/panda")
  list(APPEND regenerated panda)
endif()
foreach(robot ${regenerated})
  if(robot STREQUAL "panda")
    set(root ${FABRICS_DATA_DIR})
  else()
    set(root ${PROJECT_SOURCE_DIR})
  endif()
  add_test(NAME models.regenerate_${robot}
           COMMAND ${CMAKE_COMMAND} -DGEN=$<TARGET_FILE:fabrics-model-gen> -DARGS=${PROJECT_SOURCE_DIR}/tools/models/${robot}.args
                   -DROOT=${root} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/${robot}.hpp
                   -DEXPECTED=${PROJECT_SOURCE_DIR}/include/fabrics/robots/${robot}.hpp -P ${CMAKE_CURRENT_SOURCE_DIR}/regenerate.cmake)
endforeach()
endif()

# World, components, the controller and the simulator.
add_executable(fabrics_controller_tests $<TARGET_OBJECTS:fabrics_catch_main> test_world.cpp test_controller.cpp test_energy.cpp test_components.cpp test_batch.cpp
                                        test_sim.cpp test_reliability.cpp test_approach.cpp)
target_link_libraries(fabrics_controller_tests PRIVATE ${FABRICS_LIB} Catch2::Catch2)
target_compile_options(fabrics_controller_tests PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
target_include_directories(fabrics_controller_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # lanes_checks.inc
fabrics_test_target(fabrics_controller_tests)
catch_discover_tests(fabrics_controller_tests EXTRA_ARGS --warn NoTests)
# The batch tests again with the kernels capped at SSE2 and at AVX2 + FMA (FABRICS_SIMD, core/simd.hpp),
# so every kernel set a portable binary dispatches to is checked against the per-pair formulas on a
# machine that runs a wider one. (Where the CPU lacks a set, the cap runs the widest it has.)
foreach(set sse2 avx2)
  add_test(NAME "batch kernels capped at ${set}" COMMAND fabrics_controller_tests "[batch]" --warn NoTests)
  set_tests_properties("batch kernels capped at ${set}" PROPERTIES ENVIRONMENT FABRICS_SIMD=${set})
endforeach()

# The planners beside the fabric (fabrics_planner, top-level CMakeLists.txt), where OMPL is found.
# Without it the rest of the suite is unchanged, and fabrics-eval --planner says it is not built.
if(FABRICS_HAVE_OMPL)
  add_executable(fabrics_plan_tests $<TARGET_OBJECTS:fabrics_catch_main> test_plan.cpp)
  target_link_libraries(fabrics_plan_tests PRIVATE fabrics_planner Catch2::Catch2)
  target_compile_options(fabrics_plan_tests PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
  fabrics_test_target(fabrics_plan_tests)
  catch_discover_tests(fabrics_plan_tests EXTRA_ARGS --warn NoTests)
elseif(NOT FABRICS_SANITIZE)
  add_test(NAME tools.eval_planner_not_built COMMAND fabrics-eval --problems none.json --planner rrtconnect)
  set_tests_properties(tools.eval_planner_not_built PROPERTIES PASS_REGULAR_EXPRESSION "--planner: not built")
endif()

# The batched barrier kernels again, built for this machine (-march=native: AVX2/FMA or AVX-512
# lanes where it has them), so the kernels of its widest instruction set are tested where they run.
# Header-only (no fabrics::instantiations, which is portable unless FABRICS_NATIVE); its tests are
# named "native: ...".
add_executable(fabrics_native_tests $<TARGET_OBJECTS:fabrics_catch_main> test_batch.cpp)
target_link_libraries(fabrics_native_tests PRIVATE fabrics::fabrics Catch2::Catch2)
target_include_directories(fabrics_native_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # lanes_checks.inc
# (-Wno-maybe-uninitialized: GCC 12 warns inside its own AVX-512 headers on the undefined source operands
# of Eigen's rounding intrinsics)
target_compile_options(fabrics_native_tests PRIVATE -march=native -Wno-maybe-uninitialized -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
fabrics_test_target(fabrics_native_tests)
catch_discover_tests(fabrics_native_tests TEST_PREFIX "native: " EXTRA_ARGS --warn NoTests)

# ppo: networks, losses, optimiser, checkpoints, the Pendulum learning test (Eigen only).
add_executable(fabrics_ppo_tests $<TARGET_OBJECTS:fabrics_catch_main> test_ppo_nn.cpp test_ppo_algo.cpp)
target_link_libraries(fabrics_ppo_tests PRIVATE fabrics::ppo Catch2::Catch2)
target_compile_options(fabrics_ppo_tests PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/eigen_config.hpp)
fabrics_test_target(fabrics_ppo_tests)
catch_discover_tests(fabrics_ppo_tests EXTRA_ARGS --warn NoTests)

# ppo over MPI: 2 ranks on loopback (Open MPI: --oversubscribe, and --allow-run-as-root for CI's root).
# The plain build's only: under the sanitizers Open MPI's own allocations already needed leak
# checking off, the layer is a thin wrapper over buffers the PPO tests run under ASan, and its
# executable was the sanitized build's second heaviest object (113 s of clang on the 2-core Xeon).
if(FABRICS_SANITIZE)
elseif(TARGET fabrics::ppo_mpi AND MPIEXEC_EXECUTABLE)
  add_executable(fabrics_mpi_tests test_mpi.cpp)
  target_link_libraries(fabrics_mpi_tests PRIVATE fabrics::ppo_mpi Catch2::Catch2)
  fabrics_test_target(fabrics_mpi_tests)
  set(FABRICS_MPIEXEC_FLAGS "")
  execute_process(COMMAND ${MPIEXEC_EXECUTABLE} --version OUTPUT_VARIABLE FABRICS_MPIEXEC_VERSION ERROR_QUIET)
  if(FABRICS_MPIEXEC_VERSION MATCHES "Open MPI|OpenRTE")
    set(FABRICS_MPIEXEC_FLAGS --oversubscribe --allow-run-as-root --mca btl self,vader)
  endif()
  add_test(NAME ppo.mpi
           COMMAND ${MPIEXEC_EXECUTABLE} ${FABRICS_MPIEXEC_FLAGS} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
                   $<TARGET_FILE:fabrics_mpi_tests> ${MPIEXEC_POSTFLAGS})
  # vader's single-copy (CMA) needs ptrace rights containers often lack; plain shared memory works.
  set_tests_properties(ppo.mpi PROPERTIES TIMEOUT 300 ENVIRONMENT "OMPI_MCA_btl_vader_single_copy_mechanism=none;ASAN_OPTIONS=detect_leaks=0")
else()
  add_test(NAME ppo.mpi COMMAND sh -c "echo 'ppo.mpi skipped: MPI not found (Debian: libopenmpi-dev openmpi-bin; tools/install_deps.sh installs them)'; exit 77")
  set_tests_properties(ppo.mpi PROPERTIES SKIP_RETURN_CODE 77)
endif()

# The evaluation tools end to end (MotionBenchMaker box scene when ../shared/data is there).
if(NOT FABRICS_SANITIZE)
add_test(NAME tools.eval_cli
         COMMAND ${CMAKE_COMMAND} -DIMPORT=$<TARGET_FILE:fabrics-mbm-import> -DSCENES=$<TARGET_FILE:fabrics-scenes>
                 -DEVAL=$<TARGET_FILE:fabrics-eval> -DMBM_DIR=${FABRICS_DATA_DIR}/problems/mbm/panda/box_panda
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli.cmake)
# fabrics-mbm-import marks the object between the fingers at the goal as the hand's allowed contact.
add_test(NAME tools.mbm_grasp_targets
         COMMAND ${CMAKE_COMMAND} -DIMPORT=$<TARGET_FILE:fabrics-mbm-import> -DWORK=${CMAKE_CURRENT_BINARY_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/mbm_grasp.cmake)
endif()

# Fuzz targets (test/fuzz/fuzz_targets.cpp): every build replays their corpus — the seeds and every
# input a fuzzing run found — through them (fabrics_fuzz_replay, any compiler); tools/fuzz.sh fuzzes
# them with clang's libFuzzer (fabrics_fuzz, FABRICS_BUILD_FUZZ: on in the sanitize preset). Where
# both are built, the targets compile once, header-only and coverage-instrumented, and both
# executables link that object.
find_package(yaml-cpp REQUIRED)
option(FABRICS_BUILD_FUZZ "Build the libFuzzer binary fabrics_fuzz (clang)" OFF)
if(FABRICS_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FABRICS_BUILD_FUZZ needs clang (libFuzzer): configure with the sanitize preset")
  endif()
  add_library(fabrics_fuzz_targets OBJECT fuzz/fuzz_targets.cpp)
  target_link_libraries(fabrics_fuzz_targets PUBLIC fabrics::fabrics fabrics::ppo yaml-cpp)
  target_compile_options(fabrics_fuzz_targets PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  fabrics_test_target(fabrics_fuzz_targets)
  add_executable(fabrics_fuzz $<TARGET_OBJECTS:fabrics_fuzz_targets>)
  target_link_libraries(fabrics_fuzz PRIVATE fabrics_fuzz_targets)
  target_link_options(fabrics_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  add_executable(fabrics_fuzz_replay $<TARGET_OBJECTS:fabrics_fuzz_targets> fuzz/replay_main.cpp)
  target_link_libraries(fabrics_fuzz_replay PRIVATE fabrics_fuzz_targets)
  target_link_options(fabrics_fuzz_replay PRIVATE -fsanitize=address,undefined)
else()
  add_executable(fabrics_fuzz_replay fuzz/fuzz_targets.cpp fuzz/replay_main.cpp)
  target_link_libraries(fabrics_fuzz_replay PRIVATE ${FABRICS_LIB} fabrics::ppo yaml-cpp)
  fabrics_test_target(fabrics_fuzz_replay)
endif()
foreach(t urdf problem_set mbm checkpoint fabric)
  set(extra "")
  if(t STREQUAL "urdf")
    set(extra ${PROJECT_SOURCE_DIR}/tools/models)
  endif()
  add_test(NAME fuzz.replay_${t} COMMAND fabrics_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${t} ${extra})
  set(env FABRICS_FUZZ_TARGET=${t})
  if(t STREQUAL "urdf")  # urdfdom 3.0.1 leaks its partial model on a failed tree build (a corpus input)
    list(APPEND env ASAN_OPTIONS=detect_leaks=0:abort_on_error=1)
  endif()
  set_tests_properties(fuzz.replay_${t} PROPERTIES ENVIRONMENT "${env}")
endforeach()

# The rollout viewer and SVG plots (three.js from tools/node_modules), and the viewer in headless Chromium.
if(NOT FABRICS_SANITIZE)
set(FABRICS_HAVE_THREE OFF)
if(EXISTS ${FABRICS_THREE_JS})
  set(FABRICS_HAVE_THREE ON)
  add_test(NAME tools.viewer
           COMMAND ${CMAKE_COMMAND} -DSCENES=$<TARGET_FILE:fabrics-scenes> -DEVAL=$<TARGET_FILE:fabrics-eval>
                   -DVIEW=$<TARGET_FILE:fabrics-view> -DPLOT=$<TARGET_FILE:fabrics-plot> -DWORK=${CMAKE_CURRENT_BINARY_DIR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer.cmake)
else()
  add_test(NAME tools.viewer COMMAND sh -c "echo 'tools.viewer skipped: three.js not found at ${FABRICS_THREE_JS} (npm ci --prefix tools; tools/install_deps.sh does)'; exit 77")
  set_tests_properties(tools.viewer PROPERTIES SKIP_RETURN_CODE 77)
endif()
find_program(CHROMIUM NAMES chromium chromium-browser)
if(CHROMIUM AND EXISTS ${FABRICS_THREE_JS})
  add_test(NAME tools.viewer_browser
           COMMAND ${CMAKE_COMMAND} -DSCENES=$<TARGET_FILE:fabrics-scenes> -DEVAL=$<TARGET_FILE:fabrics-eval>
                   -DCHROMIUM=${CHROMIUM} -DWORK=${CMAKE_CURRENT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer_browser.cmake)
  set_tests_properties(tools.viewer_browser PROPERTIES TIMEOUT 400)
else()
  add_test(NAME tools.viewer_browser
           COMMAND sh -c "echo 'tools.viewer_browser skipped: needs chromium (Debian package chromium; tools/install_deps.sh --optional chromium) and three.js'; exit 77")
  set_tests_properties(tools.viewer_browser PROPERTIES SKIP_RETURN_CODE 77)
endif()
endif()

# The example trainer's environment, config and a short training run (fabrics + ppo).
add_executable(fabrics_trainer_tests $<TARGET_OBJECTS:fabrics_catch_main> test_trainer.cpp ../examples/trainer/demonstrations.cpp)
target_link_libraries(fabrics_trainer_tests PRIVATE trainer_core Catch2::Catch2)
if(TARGET fabrics_planner)  # the planner demonstrations of the warm start
  target_link_libraries(fabrics_trainer_tests PRIVATE fabrics_planner)
endif()
fabrics_test_target(fabrics_trainer_tests)
catch_discover_tests(fabrics_trainer_tests EXTRA_ARGS --warn NoTests)
if(FABRICS_BUILD_EXAMPLES AND NOT FABRICS_SANITIZE)  # the trainer CLI, its --resume and fabrics-eval --policy end to end
  add_test(NAME tools.trainer_cli
           COMMAND ${CMAKE_COMMAND} -DTRAINER=$<TARGET_FILE:trainer> -DSCENES=$<TARGET_FILE:fabrics-scenes>
                   -DEVAL=$<TARGET_FILE:fabrics-eval> -DWORK=${CMAKE_CURRENT_BINARY_DIR} -DHAVE_THREE=${FABRICS_HAVE_THREE}
                   -DHAVE_PLANNER=${FABRICS_HAVE_OMPL}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/trainer_cli.cmake)
  set_tests_properties(tools.trainer_cli PROPERTIES TIMEOUT 300)
  if(TARGET fabrics::ppo_mpi AND MPIEXEC_EXECUTABLE)  # mpirun -np 2 trainer ≡ trainer with twice the envs
    list(JOIN FABRICS_MPIEXEC_FLAGS " " mpi_flags)
    add_test(NAME tools.trainer_mpi
             COMMAND ${CMAKE_COMMAND} -DTRAINER=$<TARGET_FILE:trainer> -DSCENES=$<TARGET_FILE:fabrics-scenes>
                     -DWORK=${CMAKE_CURRENT_BINARY_DIR} "-DMPIRUN=${MPIEXEC_EXECUTABLE} ${mpi_flags} ${MPIEXEC_NUMPROC_FLAG} 2"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/trainer_mpi.cmake)
    set_tests_properties(tools.trainer_mpi PROPERTIES TIMEOUT 300 ENVIRONMENT "OMPI_MCA_btl_vader_single_copy_mechanism=none;ASAN_OPTIONS=detect_leaks=0")
  endif()
endif()

# The Python module (tools/python): pytest suites run by the system's python3 against a C++ reference
# program (test/python/reference.cpp), and its two ways of installation. Where python3-pytest or
# python3-numpy is missing the tests are skipped, saying so.
if(FABRICS_HAVE_PYTHON AND NOT FABRICS_SANITIZE)
  add_executable(fabrics_py_reference python/reference.cpp)
  target_link_libraries(fabrics_py_reference PRIVATE trainer_core)
  fabrics_test_target(fabrics_py_reference)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import numpy, pytest" RESULT_VARIABLE no_pytest OUTPUT_QUIET ERROR_QUIET)
  set(py_env "PYTHONPATH=${FABRICS_PYTHON_OUTPUT_DIR}" "FABRICS_PY_REFERENCE=$<TARGET_FILE:fabrics_py_reference>"
             "FABRICS_SCENES=$<TARGET_FILE:fabrics-scenes>" "PYTHONDONTWRITEBYTECODE=1")
  set(py_suites bindings)
  if(FABRICS_BUILD_EXAMPLES)
    list(APPEND py_suites policy)
    list(APPEND py_env "FABRICS_TRAINER=$<TARGET_FILE:trainer>")
  endif()
  foreach(suite ${py_suites})
    if(no_pytest)
      add_test(NAME python.${suite} COMMAND sh -c "echo 'python.${suite} skipped: needs python3-numpy and python3-pytest (tools/install_deps.sh installs them)'; exit 77")
      set_tests_properties(python.${suite} PROPERTIES SKIP_RETURN_CODE 77)
    else()
      add_test(NAME python.${suite}
               COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest_${suite}
                       ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${suite}.py)
      set_tests_properties(python.${suite} PROPERTIES TIMEOUT 600 ENVIRONMENT "${py_env}")
    endif()
  endforeach()
  add_test(NAME python.install
           COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/python_install
                   -DPYTHON=${Python_EXECUTABLE} -DINSTALL_DIR=${FABRICS_PYTHON_INSTALL_DIR} -DDEFAULT_PREFIX=${CMAKE_INSTALL_PREFIX}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/python/install.cmake)
  set_tests_properties(python.install PROPERTIES TIMEOUT 600)
endif()

# The component concept speaks at the user's line: a type missing part of it fails to compile with
# the concept's sentence (test/concept_fail.cpp).
foreach(case IN ITEMS NO_UPDATE NO_TERM)
  add_test(NAME components.concept_${case}
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only -DFABRICS_CONCEPT_${case} -I${PROJECT_SOURCE_DIR}/include
                   -I${EIGEN3_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/concept_fail.cpp)
endforeach()
set_tests_properties(components.concept_NO_UPDATE PROPERTIES PASS_REGULAR_EXPRESSION "needs `void update\\(const TickKinematics<N>& tick\\)`")
set_tests_properties(components.concept_NO_TERM PROPERTIES PASS_REGULAR_EXPRESSION "the type contributes nothing")
