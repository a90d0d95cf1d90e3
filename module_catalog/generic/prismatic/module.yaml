name: prismatic
kind: joint
family: generic
id_prefix: p
description: >
  A linear axis: a rail of `length` along `axis` from the joint, and a carriage sliding on
  it. The joint sits at `offset` from the input flange, its frame turned by `rpy`; the
  output flange sits at `out_offset` from the carriage.
connectors:
  in:
    role: input
    link: rail
    type: iso_flange
    size: 63
    gender: female
    description: input flange at the rail's start
  out:
    role: output
    link: flange
    type: iso_flange
    size: 63
    gender: male
    description: output flange on the carriage
parameters:
  axis:
    type: vector3
    default: [0.0, 0.0, 1.0]
    range: [-1.0, 1.0]
    nonzero: true
    description: Direction of travel in the joint frame (the input flange's frame turned by rpy; normalized).
  offset:
    type: vector3
    default: [0.0, 0.0, 0.0]
    range: [-0.5, 0.5]
    unit: m
    description: Position of the joint (the rail's start) relative to the input flange.
  rpy:
    type: vector3
    default: [0.0, 0.0, 0.0]
    range: [-6.2832, 6.2832]
    unit: rad
    description: Orientation of the joint frame relative to the input flange (roll, pitch, yaw about the fixed x, y, z axes, as a URDF origin).
  length:
    type: float
    default: 0.3
    range: [0.05, 2.0]
    unit: m
    description: Length of the rail (draw only; travel is set by the joint limits).
  out_offset:
    type: vector3
    default: [0.0, 0.0, 0.03]
    range: [-0.5, 0.5]
    unit: m
    description: Position of the output flange relative to the carriage.
  mass:
    type: float
    default: 1.5
    range: [0.1, 50.0]
    unit: kg
    description: Mass of the rail (the carriage weighs a fifth of it).
  color:
    type: rgba
    default: [0.55, 0.55, 0.58, 1.0]
    description: Colour of the rail.
joints:
  joint:
    limits: {lower: 0.0, upper: 0.25, velocity: 0.5, effort: 400.0}
    actuator: {kp: 2000.0, damping: 400.0, armature: 10.0}
