# Installs this build's `fabrics` component (headers, CMake package and, where built,
# fabrics::instantiations) into a fresh temporary prefix, then configures, builds and runs the
# consumer project in this folder against it with find_package(fabrics CONFIG REQUIRED).
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "command failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run(${CMAKE_COMMAND} --install ${BINARY_DIR} --component fabrics --prefix ${prefix})
run(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/consumer -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_BUILD_TYPE=)  # no optimisation: this checks the package, and -O0 compiles fastest
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer -j2)
run(${WORK_DIR}/consumer/consumer)
if(EXISTS ${WORK_DIR}/consumer/consumer_instantiated)
  run(${WORK_DIR}/consumer/consumer_instantiated)
elseif(WITH_INSTANTIATIONS)
  message(FATAL_ERROR "fabrics::instantiations was built but the consumer did not find it")
endif()
message(STATUS "consumers built and ran against ${prefix}")
