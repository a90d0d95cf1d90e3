# Modular SCARA arms of 2 to 6 joint modules: the E1's first joint (yaw 1.57), then 1 to 5
# more joint modules whose zero positions vary a little.
name: scara
description: SCARA arms of 2 to 6 joint modules.
targets_per_robot: 8
modules:
  - scara_base
  - {module: scara_joint, yaw: 1.57}
  - repeat: [1, 5]
    choose:
      - {module: scara_joint, yaw: {uniform: [-0.3, 0.3]}}
  - scara_ee
