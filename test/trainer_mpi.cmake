# The trainer under mpirun: 2 ranks × 2 environments train like one process with 4 (environments are
# numbered globally; one minibatch per epoch on both sides), the held-out evaluation shared by the
# ranks (each rolls out every other problem) reports what one process's does, the log counts every
# rank's steps, and --resume continues a data-parallel run from its checkpoint.
file(REMOVE_RECURSE ${WORK}/trainer_mpi)
file(MAKE_DIRECTORY ${WORK}/trainer_mpi)
set(D ${WORK}/trainer_mpi)
file(WRITE ${D}/cfg.json [=[
{"mix": {"wall": 1.0}, "pool_size": 4, "envs": 2, "threads": 1, "total_steps": 64, "checkpoint_every": 1, "mlp_hidden": [16],
 "eval_every": 1, "eval_limit": 100, "switch_bias": 0.7,
 "ppo": {"horizon": 8, "epochs": 2, "minibatch_size": 32},
 "env": {"bps": {"resolution": 4}, "explore": {"resolution": 4}, "episode_time": 3.0}}
]=])
# 7 held-out problems: an odd count, so the ranks' shares differ in size.
execute_process(COMMAND ${SCENES} --family forest --count 7 --seed 5 --out ${D}/held_out.json RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fabrics-scenes failed: ${err}")
endif()
separate_arguments(MPIRUN UNIX_COMMAND "${MPIRUN}")
execute_process(COMMAND ${MPIRUN} ${TRAINER} --config ${D}/cfg.json --out ${D}/ranks --quiet
                --eval-problems ${D}/held_out.json
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mpirun trainer failed (${rc}): ${out} ${err}")
endif()
execute_process(COMMAND ${TRAINER} --config ${D}/cfg.json --out ${D}/single --envs 4 --quiet
                --eval-problems ${D}/held_out.json RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "single-process trainer failed: ${err}")
endif()
# Columns: 1 env_steps, 5 episodes, 9 unique_cells, 10 mean_return, 12 value_loss, 16 eval_success,
# 17 eval_collision (first 5 digits).
function(columns file out)
  file(STRINGS ${file} rows)
  list(REMOVE_AT rows 0)
  set(acc "")
  foreach(row ${rows})
    string(REPLACE "," ";" f "${row}")
    foreach(i 1 5 9 10 12 16 17)
      list(GET f ${i} v)
      string(SUBSTRING "${v}" 0 6 v)
      string(APPEND acc "${v} ")
    endforeach()
    string(APPEND acc "| ")
  endforeach()
  set(${out} "${acc}" PARENT_SCOPE)
endfunction()
columns(${D}/ranks/log.csv a)
columns(${D}/single/log.csv b)
message(STATUS "2 ranks x 2 envs: ${a}")
message(STATUS "1 rank  x 4 envs: ${b}")
if(NOT a STREQUAL b)
  message(FATAL_ERROR "2 ranks x 2 environments differ from 1 process x 4:\n  ${a}\n  ${b}")
endif()
if(NOT a MATCHES "^32 .*\\| 64 ")
  message(FATAL_ERROR "log.csv does not count both ranks' steps: ${a}")
endif()
file(STRINGS ${D}/ranks/log.csv rows)
list(GET rows 1 row)
string(REPLACE "," ";" f "${row}")
list(GET f 16 success)
if(NOT success GREATER 0 OR NOT success LESS 1)
  message(FATAL_ERROR "the first evaluation's success (${success}) is not strictly between 0 and 1 of the 7 problems, so "
                      "it cannot show whether the ranks' shares were summed")
endif()
file(GLOB leftovers ${D}/ranks/.eval_policy*)
if(leftovers)
  message(FATAL_ERROR "the ranks' evaluation copies of the policy were not removed: ${leftovers}")
endif()
execute_process(COMMAND ${MPIRUN} ${TRAINER} --config ${D}/cfg.json --out ${D}/ranks --steps 96 --resume --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "mpirun trainer --resume failed (${rc}): ${out} ${err}")
endif()
file(STRINGS ${D}/ranks/log.csv rows)
list(LENGTH rows n)
if(NOT n EQUAL 4)
  message(FATAL_ERROR "after --resume log.csv has ${n} lines, expected 4")
endif()
