# Runs fabrics-model-gen with a model's argument file and checks the output equals the bundled header.
execute_process(COMMAND ${GEN} --args-file ${ARGS} --data-root ${ROOT} --out ${OUT} RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fabrics-model-gen failed: ${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT} ${EXPECTED} RESULT_VARIABLE diff)
if(NOT diff EQUAL 0)
  message(FATAL_ERROR "${EXPECTED} differs from the generator's output ${OUT}: regenerate it")
endif()
