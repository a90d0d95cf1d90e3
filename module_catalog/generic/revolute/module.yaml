name: revolute
kind: joint
family: generic
id_prefix: j
description: >
  A revolute actuator between two ISO flanges. The joint sits at `offset` from the input
  flange, its frame turned by `rpy`, and turns about `axis`; the output flange sits at
  `out_offset` from the joint, in the rotating frame.
connectors:
  in:
    role: input
    link: housing
    type: iso_flange
    size: 63
    gender: female
    description: input flange (bolted to the previous module)
  out:
    role: output
    link: flange
    type: iso_flange
    size: 63
    gender: male
    description: output flange, turning with the joint
parameters:
  axis:
    type: vector3
    default: [0.0, 0.0, 1.0]
    range: [-1.0, 1.0]
    nonzero: true
    description: Joint axis in the joint frame (the input flange's frame turned by rpy; normalized).
  offset:
    type: vector3
    default: [0.0, 0.0, 0.06]
    range: [-0.5, 0.5]
    unit: m
    description: Position of the joint relative to the input flange.
  rpy:
    type: vector3
    default: [0.0, 0.0, 0.0]
    range: [-6.2832, 6.2832]
    unit: rad
    description: Orientation of the joint frame relative to the input flange (roll, pitch, yaw about the fixed x, y, z axes, as a URDF origin); the axis and the output flange are in that frame.
  out_offset:
    type: vector3
    default: [0.0, 0.0, 0.04]
    range: [-0.5, 0.5]
    unit: m
    description: Position of the output flange relative to the joint, in the rotating frame.
  radius:
    type: float
    default: 0.04
    range: [0.015, 0.15]
    unit: m
    description: Radius of the housing and rotor.
  mass:
    type: float
    default: 0.8
    range: [0.05, 20.0]
    unit: kg
    description: Mass of the actuator (housing 60 %, rotor 40 %).
  color:
    type: rgba
    default: [0.15, 0.35, 0.70, 1.0]
    description: Colour of the housing.
joints:
  joint:
    limits: {lower: -3.1416, upper: 3.1416, velocity: 3.0, effort: 80.0}
    actuator: {kp: 100.0, damping: 16.0, armature: 0.1}
