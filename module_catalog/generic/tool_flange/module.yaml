name: tool_flange
kind: tool
family: generic
id_prefix: tool
description: >
  A tool flange with a pointer: its tool centre point (tcp) lies `length` along the
  flange's z axis. A tool (a gripper, say) can mount on its tcp.
connectors:
  in:
    role: input
    link: flange
    type: iso_flange
    size: 63
    gender: female
  tool:
    role: output
    link: tcp
    type: tool_mount
    size: 40
    gender: male
    description: tool mount at the tool centre point
parameters:
  length:
    type: float
    default: 0.05
    range: [0.0, 0.5]
    unit: m
    description: Distance from the flange to the tool centre point.
  radius:
    type: float
    default: 0.03
    range: [0.005, 0.1]
    unit: m
    description: Radius of the flange disc.
  mass:
    type: float
    default: 0.2
    range: [0.01, 10.0]
    unit: kg
    description: Mass of the flange and pointer.
  color:
    type: rgba
    default: [0.85, 0.20, 0.15, 1.0]
    description: Colour of the pointer.
end_effectors: [tcp]
