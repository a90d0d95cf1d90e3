name: scara_joint
kind: joint
family: scara
id_prefix: j
description: >
  One joint module of the modular SCARA "E1": a motor turning a horizontal bar about the
  vertical axis. Each module raises the arm by 0.1122 m and reaches 0.2251 m further out;
  the next module mounts at the bar's end, a tool below it.
connectors:
  in:
    role: input
    link: motor
    type: scara_link
    size: 80
    gender: female
    description: motor flange
  out:
    role: output
    link: out
    type: scara_link
    size: 80
    gender: male
    description: fixing bar at the bar's end, where the next scara_joint mounts
  tool:
    role: output
    link: tool
    type: scara_tool
    size: 30
    gender: male
    description: tool mount at the bar's end, at the height of the joint
parameters:
  yaw:
    type: float
    default: 0.0
    range: [-3.1416, 3.1416]
    unit: rad
    description: Yaw of the joint's zero position about the vertical axis (1.57 for the E1's first joint).
joints:
  joint:
    limits: {lower: -3.14, upper: 3.14, velocity: 10.0, effort: 10.0}
    actuator: {kp: 50.0, kv: 14.0, damping: 1.0, armature: 0.01}
