name: fixed_base
kind: base
family: generic
id_prefix: base
description: >
  A cylindrical pedestal fixed to the ground. Its top carries an ISO flange for the first
  module.
connectors:
  out:
    role: output
    link: flange
    type: iso_flange
    size: 63
    gender: male
    description: top flange of the pedestal
parameters:
  height:
    type: float
    default: 0.1
    range: [0.01, 2.0]
    unit: m
    description: Height of the pedestal (the flange's height above the ground).
  radius:
    type: float
    default: 0.08
    range: [0.02, 0.5]
    unit: m
    description: Radius of the pedestal.
  color:
    type: rgba
    default: [0.30, 0.30, 0.33, 1.0]
    description: Colour of the pedestal.
