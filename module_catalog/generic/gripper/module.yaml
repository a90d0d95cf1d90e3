name: gripper
kind: tool
family: generic
id_prefix: grip
description: >
  A parallel two-finger gripper for a tool flange's tool mount: a palm and two fingers of
  `finger_length` sliding apart along the palm's y axis (joints `left` and `right`, 0 when
  closed, each opening by up to 0.04 m). End effectors: `tcp` between the fingertips, and
  `left_tip` and `right_tip` at the inner edge of each fingertip.
connectors:
  in:
    role: input
    link: palm
    type: tool_mount
    size: 40
    gender: female
    description: mounts on a tool flange's tool mount
parameters:
  finger_length:
    type: float
    default: 0.05
    range: [0.01, 0.2]
    unit: m
    description: Length of the fingers beyond the palm.
  palm_width:
    type: float
    default: 0.1
    range: [0.04, 0.3]
    unit: m
    description: Width of the palm (the fingers' travel is set by the joint limits).
  mass:
    type: float
    default: 0.4
    range: [0.05, 5.0]
    unit: kg
    description: Mass of the gripper (palm 80 %, each finger 10 %).
  color:
    type: rgba
    default: [0.25, 0.25, 0.28, 1.0]
    description: Colour of the palm.
joints:
  left:
    limits: {lower: 0.0, upper: 0.04, velocity: 0.1, effort: 40.0}
    actuator: {kp: 400.0, damping: 40.0, armature: 0.2}
  right:
    limits: {lower: 0.0, upper: 0.04, velocity: 0.1, effort: 40.0}
    actuator: {kp: 400.0, damping: 40.0, armature: 0.2}
end_effectors: [tcp, left_tip, right_tip]
