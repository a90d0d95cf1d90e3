# Copied from /work/main/examples/tasks/mixed_train.yaml when the run started.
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
- name: 3dof_O
  robot: files/00_scara_3dof.yaml
  target:
  - 0.3325683
  - 0.0657366
  - 0.3746
- name: 3dof_H
  robot: files/00_scara_3dof.yaml
  target:
  - 0.3305805
  - -0.1326121
  - 0.3746
- name: 4dof_O
  robot: files/01_scara_4dof.yaml
  target:
  - 0.3325683
  - 0.0657366
  - 0.4868
- name: 4dof_H
  robot: files/01_scara_4dof.yaml
  target:
  - 0.3305805
  - -0.1326121
  - 0.4868
- family: files/02_scara.yaml
  n: 8
  seed: 0
  name: scara
  target:
    random_around_home: 0.5
- family: files/03_arm.yaml
  n: 8
  seed: 0
  name: arm
  target:
    random_around_home: 0.5
