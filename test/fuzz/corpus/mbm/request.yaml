start_state:
  joint_state:
    name: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    position: [0, -0.785, 0, -2.356, 0, 1.571, 0.785]
goal_constraints:
  - joint_constraints:
      - {joint_name: panda_joint1, position: 0.5}
      - {joint_name: panda_joint2, position: -0.3}
      - {joint_name: panda_joint4, position: -2.0}
