# Unseen targets for fast adaptation: the logo's H-right, O-left and S points, for the 3
# DoF and 4 DoF SCARA. Same settings and padding as the training tasks.
name: logo_targets
env: {substeps: 20, action_mode: delta, max_delta: 0.05, max_steps: 200, init: random, init_range: 0.5}
schedule: random
descriptor: true
max_dof: 6
tasks:
  - {name: 3dof_Hright, robot: ../scara_3dof.yaml, target: [0.3305805, -0.0985179, 0.3746]}
  - {name: 3dof_Oleft, robot: ../scara_3dof.yaml, target: [0.3355224, 0.0344309, 0.3746]}
  - {name: 3dof_S, robot: ../scara_3dof.yaml, target: [0.3013209, 0.1647450, 0.3746]}
  - {name: 4dof_Hright, robot: ../scara_4dof.yaml, target: [0.3305805, -0.0985179, 0.4868]}
  - {name: 4dof_Oleft, robot: ../scara_4dof.yaml, target: [0.3355224, 0.0344309, 0.4868]}
  - {name: 4dof_S, robot: ../scara_4dof.yaml, target: [0.3013209, 0.1647450, 0.4868]}
