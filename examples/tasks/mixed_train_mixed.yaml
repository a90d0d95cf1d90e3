# mixed_train.yaml's 20 tasks twice: as they are (nominal) and under the reality-gap
# perturbation model (names ending in _p: new servo gains and damping, link masses,
# observation noise and one step of latency every episode, modrobot.learning.
# Perturbation's defaults). Training on it mixes nominal and perturbed episodes, and
# the periodic evaluation, which picks best.pt, reads both. Fine-tuning a nominal run:
#   modrobot adapt RUN --tasks examples/tasks/mixed_train_mixed.yaml --fine-tune --steps 40000
name: mixed_train_mixed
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
  - {name: 3dof_O_p, robot: ../scara_3dof.yaml, target: [0.3325683, 0.0657366, 0.3746], perturbation: true}
  - {name: 3dof_H_p, robot: ../scara_3dof.yaml, target: [0.3305805, -0.1326121, 0.3746], perturbation: true}
  - {name: 4dof_O_p, robot: ../scara_4dof.yaml, target: [0.3325683, 0.0657366, 0.4868], perturbation: true}
  - {name: 4dof_H_p, robot: ../scara_4dof.yaml, target: [0.3305805, -0.1326121, 0.4868], perturbation: true}
  - {family: ../families/scara.yaml, n: 8, seed: 0, name: scara_p, target: {random_around_home: 0.5}, perturbation: true}
  - {family: ../families/arm.yaml, n: 8, seed: 0, name: arm_p, target: {random_around_home: 0.5}, perturbation: true}
