name: elbow
kind: link
family: generic
id_prefix: elbow
description: >
  A fixed bracket: a tube of `length` along z, a bend of `angle` about y, and a tube of
  `length2` along the bent z axis to the output flange.
connectors:
  in:
    role: input
    link: link
    type: iso_flange
    size: 63
    gender: female
  out:
    role: output
    link: flange
    type: iso_flange
    size: 63
    gender: male
parameters:
  angle:
    type: float
    default: 1.5708
    range: [-3.1416, 3.1416]
    unit: rad
    description: Bend about the y axis.
  length:
    type: float
    default: 0.05
    range: [0.0, 1.0]
    unit: m
    description: Tube length before the bend.
  length2:
    type: float
    default: 0.05
    range: [0.0, 1.0]
    unit: m
    description: Tube length after the bend.
  radius:
    type: float
    default: 0.03
    range: [0.005, 0.2]
    unit: m
    description: Tube radius.
  mass:
    type: float
    default: 0.3
    range: [0.01, 20.0]
    unit: kg
    description: Mass of the bracket.
  color:
    type: rgba
    default: [0.80, 0.80, 0.83, 1.0]
    description: Colour of the bracket.
