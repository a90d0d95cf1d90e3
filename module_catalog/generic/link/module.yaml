name: link
kind: link
family: generic
id_prefix: link
description: >
  A straight tube between two ISO flanges, along the input flange's z axis.
connectors:
  in:
    role: input
    link: tube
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
  length:
    type: float
    default: 0.2
    range: [0.01, 2.0]
    unit: m
    description: Distance between the flanges.
  radius:
    type: float
    default: 0.03
    range: [0.005, 0.2]
    unit: m
    description: Tube radius.
  density:
    type: float
    default: 2.0
    range: [0.05, 50.0]
    unit: kg/m
    description: Mass per metre of tube.
  color:
    type: rgba
    default: [0.80, 0.80, 0.83, 1.0]
    description: Colour of the tube.
