# The seed paper's modular SCARA "E1" in its 4 DoF configuration.
name: scara_4dof
description: Modular SCARA E1, 4 joint modules (Kojcev et al., Hierarchical Learning for Modular Robots).
modules:
  - scara_base
  - {module: scara_joint, yaw: 1.57}
  - scara_joint
  - scara_joint
  - scara_joint
  - scara_ee
