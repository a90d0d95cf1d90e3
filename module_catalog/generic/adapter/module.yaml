name: adapter
kind: link
family: generic
id_prefix: adapter
description: >
  A rigid adapter between two ISO flanges: the output flange sits at `xyz` from the input
  flange, turned by `rpy`. With `radius` 0 it is a pure frame offset, without mass or
  geometry (as the importer's fixed URDF joints).
connectors:
  in:
    role: input
    link: in
    type: iso_flange
    size: 63
    gender: female
  out:
    role: output
    link: out
    type: iso_flange
    size: 63
    gender: male
parameters:
  xyz:
    type: vector3
    default: [0.0, 0.0, 0.05]
    range: [-2.0, 2.0]
    unit: m
    description: Position of the output flange relative to the input flange.
  rpy:
    type: vector3
    default: [0.0, 0.0, 0.0]
    range: [-6.2832, 6.2832]
    unit: rad
    description: Orientation of the output flange (roll, pitch, yaw about the fixed x, y, z axes, as a URDF origin).
  radius:
    type: float
    default: 0.03
    range: [0.0, 0.2]
    unit: m
    description: Radius of the tube drawn from flange to flange; 0 for none (no mass either).
  mass:
    type: float
    default: 0.1
    range: [0.01, 20.0]
    unit: kg
    description: Mass of the tube (ignored when radius is 0).
  color:
    type: rgba
    default: [0.80, 0.80, 0.83, 1.0]
    description: Colour of the tube.
