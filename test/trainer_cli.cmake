# The trainer and fabrics-eval --policy end to end: a tiny training run writes its log, curve,
# checkpoint and policy; --resume continues from the checkpoint; fabrics-eval rolls the policy out;
# a config with an unknown field is refused naming it.
file(REMOVE_RECURSE ${WORK}/trainer_cli)
file(MAKE_DIRECTORY ${WORK}/trainer_cli)
set(D ${WORK}/trainer_cli)
file(WRITE ${D}/cfg.json [=[
{"mix": {"wall": 1.0}, "pool_size": 4, "envs": 2, "threads": 2, "total_steps": 32, "eval_limit": 2, "eval_every": 1,
 "checkpoint_every": 1, "mlp_hidden": [16],
 "ppo": {"horizon": 8, "epochs": 1, "minibatch_size": 16},
 "env": {"bps": {"resolution": 4}, "explore": {"resolution": 4}, "episode_time": 3.0}}
]=])
execute_process(COMMAND ${SCENES} --family wall --count 2 --seed 5 --out ${D}/val.json RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fabrics-scenes failed: ${err}")
endif()
execute_process(COMMAND ${TRAINER} --config ${D}/cfg.json --out ${D}/run --eval-problems ${D}/val.json --quiet
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "trainer failed: ${err}")
endif()
foreach(f log.csv curve.svg checkpoint.safetensors trainer_state.json policy.safetensors policy.safetensors.json)
  if(NOT EXISTS ${D}/run/${f})
    message(FATAL_ERROR "trainer did not write ${f}")
  endif()
endforeach()
file(STRINGS ${D}/run/log.csv rows)
list(LENGTH rows n)
if(NOT n EQUAL 3)  # header + 2 updates of 16 steps
  message(FATAL_ERROR "log.csv has ${n} lines, expected 3")
endif()
# Resume: 2 more updates from the checkpoint; the log continues (header + 4 rows).
execute_process(COMMAND ${TRAINER} --config ${D}/cfg.json --out ${D}/run --eval-problems ${D}/val.json --steps 64 --resume --quiet
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "trainer --resume failed: ${err}")
endif()
file(STRINGS ${D}/run/log.csv rows)
list(LENGTH rows n)
list(GET rows 4 last)
if(NOT n EQUAL 5 OR NOT last MATCHES "^4,64,")
  message(FATAL_ERROR "after --resume log.csv has ${n} lines, last '${last}', expected 5 ending with update 4 at 64 steps")
endif()
execute_process(COMMAND ${EVAL} --problems ${D}/val.json --policy ${D}/run/policy.safetensors --sim ideal --quiet --json ${D}/eval.json
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "policy inference")
  message(FATAL_ERROR "fabrics-eval --policy failed: ${err}\n${out}")
endif()
file(READ ${D}/eval.json summary)
string(JSON np GET "${summary}" problems)
if(NOT np EQUAL 2)
  message(FATAL_ERROR "fabrics-eval --policy evaluated ${np} problems, expected 2")
endif()
# The policy's rollouts recorded for the viewer (where three.js is installed): every policy step's
# 30 fabric steps are frames, and the recording ends where the rollout ended.
if(HAVE_THREE)
  execute_process(COMMAND ${EVAL} --problems ${D}/val.json --policy ${D}/run/policy.safetensors --sim ideal --quiet --record ${D}/rec
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT EXISTS ${D}/rec/viewer.html)
    message(FATAL_ERROR "fabrics-eval --policy --record failed: ${err}")
  endif()
  file(READ ${D}/rec/rollouts.json data)
  string(JSON frames GET "${data}" rollouts 0 frames)
  if(frames LESS 16)  # at least one policy step: 30 fabric steps, every 2nd recorded
    message(FATAL_ERROR "policy recording has ${frames} frames")
  endif()
endif()
file(WRITE ${D}/bad.json "{\"envz\": 3}")
execute_process(COMMAND ${TRAINER} --config ${D}/bad.json --out ${D}/bad RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "unknown field 'envz'")
  message(FATAL_ERROR "a bad config was not refused clearly: ${err}")
endif()
# The warm start (where the planner is built): demonstrations of the wall pool, one cloning round
# and one DAgger round, the cloned policy (and round 0's) and its logs written, the log's first row the cloned
# policy's evaluation; a second run reads the demonstrations file, and one with other settings is
# refused naming it.
if(HAVE_PLANNER)
  file(WRITE ${D}/demo.json "{\"mix\": {\"wall\": 1.0}, \"pool_size\": 4, \"envs\": 2, \"threads\": 2, \"total_steps\": 16, \"eval_limit\": 2,
 \"mlp_hidden\": [16], \"ppo\": {\"horizon\": 8, \"epochs\": 1, \"minibatch_size\": 16},
 \"env\": {\"bps\": {\"resolution\": 4}, \"explore\": {\"resolution\": 4}, \"joint_action\": true, \"joint_posture_gain\": 50},
 \"demonstrations\": {\"problems\": 4, \"planning_time\": 0.5, \"file\": \"${D}/demos.safetensors\", \"epochs\": 2,
                     \"dagger_rounds\": 1, \"critic_warmup_updates\": 1}}")
  execute_process(COMMAND ${TRAINER} --config ${D}/demo.json --out ${D}/demo --eval-problems ${D}/val.json
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT err MATCHES "demonstrations of 4 problems" OR NOT err MATCHES "DAgger round 1")
    message(FATAL_ERROR "trainer with demonstrations failed: ${err}")
  endif()
  foreach(f ${D}/demos.safetensors ${D}/demo/policy_clone.safetensors ${D}/demo/policy_clone.safetensors.json ${D}/demo/clone.csv
          ${D}/demo/clone_rounds.csv ${D}/demo/policy_clone_round0.safetensors ${D}/demo/policy_clone_round0.safetensors.json)
    if(NOT EXISTS ${f})
      message(FATAL_ERROR "the warm start did not write ${f}")
    endif()
  endforeach()
  # round 0's clone is kept as it was: the DAgger round cloned on from it, so the last one differs
  file(SHA256 ${D}/demo/policy_clone_round0.safetensors h0)
  file(SHA256 ${D}/demo/policy_clone.safetensors h1)
  if(h0 STREQUAL h1)
    message(FATAL_ERROR "policy_clone_round0.safetensors equals the last round's clone")
  endif()
  file(STRINGS ${D}/demo/clone_rounds.csv rounds)
  file(STRINGS ${D}/demo/log.csv rows)
  list(LENGTH rounds nr)
  list(GET rows 1 first)
  if(NOT nr EQUAL 3 OR NOT first MATCHES "^0,0,")
    message(FATAL_ERROR "clone_rounds.csv has ${nr} lines (expected 3), log.csv's first row is '${first}' (expected update 0)")
  endif()
  execute_process(COMMAND ${TRAINER} --config ${D}/demo.json --out ${D}/demo2 --quiet RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "trainer with a demonstrations file failed: ${err}")
  endif()
  file(READ ${D}/demo.json text)
  string(REPLACE "\"planning_time\": 0.5" "\"planning_time\": 0.25" text "${text}")
  file(WRITE ${D}/demo_other.json "${text}")
  execute_process(COMMAND ${TRAINER} --config ${D}/demo_other.json --out ${D}/demo3 --quiet RESULT_VARIABLE rc ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT err MATCHES "demos.safetensors': demonstrations made with")
    message(FATAL_ERROR "a demonstrations file of other settings was not refused: ${err}")
  endif()
  # demonstrations.extends: a 6-problem set from the 4-problem file demonstrates problems 4 and 5 only.
  string(REPLACE "\"pool_size\": 4" "\"pool_size\": 6" text "${text}")
  string(REPLACE "\"planning_time\": 0.25" "\"planning_time\": 0.5" text "${text}")
  string(REPLACE "\"problems\": 4" "\"problems\": 6" text "${text}")
  string(REPLACE "\"file\": \"${D}/demos.safetensors\"" "\"file\": \"${D}/demos6.safetensors\", \"extends\": \"${D}/demos.safetensors\"" text "${text}")
  string(REPLACE "\"dagger_rounds\": 1" "\"dagger_rounds\": 0" text "${text}")
  file(WRITE ${D}/demo_more.json "${text}")
  execute_process(COMMAND ${TRAINER} --config ${D}/demo_more.json --out ${D}/demo4 RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT err MATCHES "extending the demonstrations of 4 problems" OR NOT err MATCHES "demonstrations of 6 problems"
     OR NOT EXISTS ${D}/demos6.safetensors)
    message(FATAL_ERROR "demonstrations.extends did not extend the 4-problem file to 6 problems: ${err}")
  endif()
endif()
