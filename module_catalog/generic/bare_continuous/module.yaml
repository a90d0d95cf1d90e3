name: bare_continuous
kind: joint
family: generic
id_prefix: j
description: >
  A bare continuous joint, as a URDF describes one: the output flange turns without limit
  about `axis` at the input flange, with no housing and no mass; the modules on either
  side carry the bodies (imported robots use it between their link modules). Its hardware
  limits are wide on purpose: set the joint's own in the spec (`limits`, `actuator`). A
  moving body must have mass: mount something with mass on it.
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
  axis:
    type: vector3
    default: [0.0, 0.0, 1.0]
    range: [-1.0, 1.0]
    nonzero: true
    description: Joint axis in the input flange's frame (normalized).
joints:
  joint:
    limits: {velocity: 1000.0, effort: 100000.0}
    actuator: {kp: 100.0, damping: 10.0, armature: 0.01}
