# Training over a robot family: the paper's four tasks and 8 SCARA arms sampled from
# examples/families/scara.yaml (seed 0; 2 to 6 joint modules), each reaching random
# targets reachable from joint values within 0.5 rad of home. The held-out robots of
# examples/adapt/family_heldout.yaml (seed 100) are not among them.
name: scara_family_train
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
max_dof: 6
tasks:
  - {name: 3dof_O, robot: ../scara_3dof.yaml, target: [0.3325683, 0.0657366, 0.3746]}
  - {name: 3dof_H, robot: ../scara_3dof.yaml, target: [0.3305805, -0.1326121, 0.3746]}
  - {name: 4dof_O, robot: ../scara_4dof.yaml, target: [0.3325683, 0.0657366, 0.4868]}
  - {name: 4dof_H, robot: ../scara_4dof.yaml, target: [0.3305805, -0.1326121, 0.4868]}
  - {family: ../families/scara.yaml, n: 8, seed: 0, name: train, target: {random_around_home: 0.5}}
