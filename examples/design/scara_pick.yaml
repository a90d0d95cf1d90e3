# The modular SCARA's joint modules, each mounted at a chosen yaw: how many, and at which
# yaw, to reach two points of the H-ROS logo's plane (examples/tasks/scara_paper.yaml)?
name: scara_pick
description: Two points of the paper's logo plane with the fewest SCARA joint modules.
inventory:
  - scara_base
  - {module: scara_joint, count: 4, params: {yaw: {choice: [0.0, 1.57]}}}
  - scara_ee
goals:
  - [0.3325683, 0.0657366, 0.3746]
  - [0.3305805, -0.1326121, 0.3746]
constraints: {collisions: false}
objective: {mass: 1.0, modules: 0.1, dof: 0.1}
