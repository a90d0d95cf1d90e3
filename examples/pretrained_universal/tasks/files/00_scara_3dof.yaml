# The seed paper's modular SCARA "E1" in its 3 DoF configuration.
name: scara_3dof
description: Modular SCARA E1, 3 joint modules (Kojcev et al., Hierarchical Learning for Modular Robots).
modules:
  - scara_base
  - {module: scara_joint, yaw: 1.57}
  - scara_joint
  - scara_joint
  - scara_ee
