# mixed_train.yaml under the reality-gap perturbation model: the same tasks, targets and
# padding, every episode drawing new servo gains and damping, link masses, observation
# noise and one step of latency (modrobot.learning.Perturbation's defaults). A robust run:
#   modrobot train examples/mlsh_mixed.yaml --tasks examples/tasks/mixed_train_robust.yaml
name: mixed_train_robust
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
perturbation: true
tasks:
  - {name: 3dof_O, robot: ../scara_3dof.yaml, target: [0.3325683, 0.0657366, 0.3746]}
  - {name: 3dof_H, robot: ../scara_3dof.yaml, target: [0.3305805, -0.1326121, 0.3746]}
  - {name: 4dof_O, robot: ../scara_4dof.yaml, target: [0.3325683, 0.0657366, 0.4868]}
  - {name: 4dof_H, robot: ../scara_4dof.yaml, target: [0.3305805, -0.1326121, 0.4868]}
  - {family: ../families/scara.yaml, n: 8, seed: 0, name: scara, target: {random_around_home: 0.5}}
  - {family: ../families/arm.yaml, n: 8, seed: 0, name: arm, target: {random_around_home: 0.5}}
