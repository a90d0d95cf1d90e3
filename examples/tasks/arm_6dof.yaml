# The generic 6 DoF arm (examples/arm_6dof.yaml) reaching four fixed targets 0.22-0.23 m
# from its end effector at home (1.16 m up), each the end effector's position at joint
# values within 0.5 rad of home (so reachable from where the episodes start). A robot no
# training set holds: `modrobot evaluate RUN --tasks examples/tasks/arm_6dof.yaml` tries a
# run on it zero-shot, `modrobot adapt` adapts one to it.
name: arm_6dof
description: The generic 6 DoF arm, four fixed reachable targets 0.22-0.23 m from home.
env:
  substeps: 20
  action_mode: delta
  max_delta: 0.05
  max_steps: 200
  init: random
  init_range: 0.5
  joint_features: true
schedule: random
descriptor: true
max_dof: 7
tasks:
  - {name: arm6_front, robot: ../arm_6dof.yaml, target: [0.2166, 0.0059, 1.1198]}
  - {name: arm6_front_left, robot: ../arm_6dof.yaml, target: [0.1956, 0.1092, 1.1199]}
  - {name: arm6_back, robot: ../arm_6dof.yaml, target: [-0.2215, 0.0255, 1.1017]}
  - {name: arm6_back_left, robot: ../arm_6dof.yaml, target: [-0.2002, 0.112, 1.1295]}
