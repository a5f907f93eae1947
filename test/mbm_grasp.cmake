# fabrics-mbm-import's grasp targets on a hand-made MotionBenchMaker problem (no shared data needed):
# the Panda's goal is its ready pose, a 4 × 8 × 4 cm block sits between the fingers at the grasp point
# (panda_hand_tcp, (0.307, 0, 0.487) m), a second cube touches the forearm (panda_link5) and a third
# is far away. Only the cube the hand's spheres touch becomes an allowed contact, of the hand's
# link (panda_link7, which carries the hand and fingers) alone; --no-grasp-targets marks nothing.
set(dir ${WORK}/mbm_grasp)
file(MAKE_DIRECTORY ${dir})
set(names "[panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7, panda_finger_joint1, panda_finger_joint2]")
file(WRITE ${dir}/scene0001.yaml "world:
  collision_objects:
    - id: target
      primitive_poses:
        - position: [0.307, 0, 0.487]
          orientation: [0, 0, 0, 1]
      primitives:
        - type: box
          dimensions: [0.04, 0.08, 0.04]
    - id: forearm_block
      primitive_poses:
        - position: [0.1, 0, 0.7]
          orientation: [0, 0, 0, 1]
      primitives:
        - type: box
          dimensions: [0.05, 0.05, 0.05]
    - id: far
      primitive_poses:
        - position: [-0.8, 0, 0.3]
          orientation: [0, 0, 0, 1]
      primitives:
        - type: box
          dimensions: [0.1, 0.1, 0.1]
")
file(WRITE ${dir}/request0001.yaml "start_state:
  joint_state:
    name: ${names}
    position: [0.3, -0.5, 0, -2.0, 0, 1.5, 0.785, 0.04, 0.04]
goal_constraints:
  - joint_constraints:
      - {joint_name: panda_joint1, position: 0}
      - {joint_name: panda_joint2, position: -0.785}
      - {joint_name: panda_joint3, position: 0}
      - {joint_name: panda_joint4, position: -2.356}
      - {joint_name: panda_joint5, position: 0}
      - {joint_name: panda_joint6, position: 1.571}
      - {joint_name: panda_joint7, position: 0.785}
")
execute_process(COMMAND ${IMPORT} --scene-dir ${dir} --out ${WORK}/grasp.json RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "1 grasp targets marked")
  message(FATAL_ERROR "fabrics-mbm-import did not mark the one grasp target: ${out}${err}")
endif()
file(READ ${WORK}/grasp.json set)
string(JSON n LENGTH "${set}" problems 0 obstacles)
if(NOT n EQUAL 3)
  message(FATAL_ERROR "expected 3 obstacles, got ${n}")
endif()
string(JSON nwho LENGTH "${set}" problems 0 obstacles 0 allowed_contact)
string(JSON who GET "${set}" problems 0 obstacles 0 allowed_contact 0)
if(NOT nwho EQUAL 1 OR NOT who STREQUAL "panda_link7")
  message(FATAL_ERROR "the cube between the fingers should be allowed for panda_link7 alone, got ${who}")
endif()
foreach(k 1 2)
  string(JSON extra ERROR_VARIABLE missing GET "${set}" problems 0 obstacles ${k} allowed_contact)
  if(NOT missing)
    message(FATAL_ERROR "obstacle ${k} (not between the fingers) was marked allowed: ${extra}")
  endif()
endforeach()
execute_process(COMMAND ${IMPORT} --scene-dir ${dir} --out ${WORK}/grasp_none.json --no-grasp-targets RESULT_VARIABLE rc OUTPUT_VARIABLE out)
file(READ ${WORK}/grasp_none.json set)
string(JSON extra ERROR_VARIABLE missing GET "${set}" problems 0 obstacles 0 allowed_contact)
if(NOT rc EQUAL 0 OR NOT missing OR NOT out MATCHES "0 grasp targets")
  message(FATAL_ERROR "--no-grasp-targets still marked a contact: ${out} ${extra}")
endif()
# --hold-out K FILE: every K-th problem goes to FILE, the rest to --out (three copies of the problem).
set(split ${WORK}/mbm_split)
file(MAKE_DIRECTORY ${split})
foreach(i 1 2 3)
  file(COPY_FILE ${dir}/scene0001.yaml ${split}/scene000${i}.yaml)
  file(COPY_FILE ${dir}/request0001.yaml ${split}/request000${i}.yaml)
endforeach()
execute_process(COMMAND ${IMPORT} --scene-dir ${split} --out ${WORK}/split_train.json --hold-out 3 ${WORK}/split_test.json
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "1 held-out problems")
  message(FATAL_ERROR "--hold-out 3 of 3 problems: ${out}${err}")
endif()
file(READ ${WORK}/split_train.json train)
file(READ ${WORK}/split_test.json test)
string(JSON ntrain LENGTH "${train}" problems)
string(JSON ntest LENGTH "${test}" problems)
string(JSON name GET "${test}" problems 0 name)
if(NOT ntrain EQUAL 2 OR NOT ntest EQUAL 1 OR NOT name MATCHES "0003")
  message(FATAL_ERROR "--hold-out 3: expected 2 train and 1 held-out problem (the third), got ${ntrain} / ${ntest} ('${name}')")
endif()
execute_process(COMMAND ${IMPORT} --scene-dir ${split} --out ${WORK}/split_train.json --hold-out 1 ${WORK}/split_test.json
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "--hold-out K needs an integer K >= 2")
  message(FATAL_ERROR "--hold-out 1 was accepted: ${err}")
endif()
