# Training over planar and spatial robots at once: the paper's four tasks, 8 SCARA arms of
# examples/families/scara.yaml (seed 0; 2 to 6 joints) and 8 spatial arms of
# examples/families/arm.yaml (seed 0; 3 to 7 revolute modules), each generated robot
# reaching random targets reachable from joint values within 0.5 rad of home (where the
# episodes start). Held out: examples/tasks/heldout_scara.yaml and heldout_arms.yaml
# (seed 100), examples/tasks/arm_6dof.yaml.
name: mixed_train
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
  - {name: 3dof_O, robot: ../scara_3dof.yaml, target: [0.3325683, 0.0657366, 0.3746]}
  - {name: 3dof_H, robot: ../scara_3dof.yaml, target: [0.3305805, -0.1326121, 0.3746]}
  - {name: 4dof_O, robot: ../scara_4dof.yaml, target: [0.3325683, 0.0657366, 0.4868]}
  - {name: 4dof_H, robot: ../scara_4dof.yaml, target: [0.3305805, -0.1326121, 0.4868]}
  - {family: ../families/scara.yaml, n: 8, seed: 0, name: scara, target: {random_around_home: 0.5}}
  - {family: ../families/arm.yaml, n: 8, seed: 0, name: arm, target: {random_around_home: 0.5}}
