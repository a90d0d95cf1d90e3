# The modular SCARA with a fifth joint module: an unseen configuration for fast adaptation.
name: scara_5dof
modules:
  - scara_base
  - {module: scara_joint, yaw: 1.57}
  - scara_joint
  - scara_joint
  - scara_joint
  - scara_joint
  - scara_ee
