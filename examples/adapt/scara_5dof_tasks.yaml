# An unseen configuration for fast adaptation: the 5 DoF SCARA reaching the centres of
# the H and the O (its end effector is 0.599 m high). Same settings and padding.
name: scara_5dof
env: {substeps: 20, action_mode: delta, max_delta: 0.05, max_steps: 200, init: random, init_range: 0.5}
schedule: random
descriptor: true
max_dof: 6
tasks:
  - {name: 5dof_O, robot: scara_5dof.yaml, target: [0.3325683, 0.0657366, 0.599]}
  - {name: 5dof_H, robot: scara_5dof.yaml, target: [0.3305805, -0.1326121, 0.599]}
