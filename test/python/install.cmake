# The module's two ways in (README "Python"), each into a fresh folder, each then imported by the
# system's python3 and stepped:
#   1. `cmake --install --component python` into a temporary prefix; and the configured default
#      location (CMAKE_INSTALL_PREFIX + FABRICS_PYTHON_INSTALL_DIR) is on that python3's sys.path;
#   2. `pip install --no-build-isolation --target` from the repository (setup.py driving CMake), on
#      this build folder (FABRICS_BUILD_DIR: incremental; a from-scratch pip build compiles the
#      library's instantiations again, minutes on 2 cores).
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()
set(check [=[
import sys, numpy as np, fabrics
where = sys.argv[1]
assert fabrics.__file__.startswith(where), (fabrics.__file__, where)
m = fabrics.robots.panda()
s = fabrics.FabricController(m).step(fabrics.FabricState(m.q_neutral), 1 / 60)
assert s.q.shape == (7,) and np.isfinite(s.q).all()
print("imported", fabrics.__file__)
]=])
file(WRITE ${WORK}/check.py "${check}")

run(${CMAKE_COMMAND} --install ${BINARY_DIR} --component python --prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} -E env PYTHONPATH=${WORK}/prefix/${INSTALL_DIR} ${PYTHON} ${WORK}/check.py ${WORK}/prefix/${INSTALL_DIR})
if(NOT DEFAULT_PREFIX STREQUAL "" AND INSTALL_DIR MATCHES "dist-packages")
  run(${PYTHON} -c "import sys; sys.exit(0 if '${DEFAULT_PREFIX}/${INSTALL_DIR}' in sys.path else 1)")
endif()

run(${CMAKE_COMMAND} -E env FABRICS_BUILD_DIR=${BINARY_DIR} ${PYTHON} -m pip install --no-build-isolation --no-deps --no-index
    --quiet --target ${WORK}/pip ${SOURCE_DIR})
run(${CMAKE_COMMAND} -E env PYTHONPATH=${WORK}/pip ${PYTHON} ${WORK}/check.py ${WORK}/pip)
message(STATUS "cmake --install and pip install both give an importable module")
