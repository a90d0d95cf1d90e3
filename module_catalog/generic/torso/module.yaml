name: torso
kind: link
family: generic
id_prefix: torso
description: >
  A torso that carries two arms: a box of `height` and `width` on an ISO flange, with a
  shoulder flange on each side (`left` on +y, `right` on -y), their z axes turned
  outwards by `shoulder_angle` from the vertical, and a `top` flange for a head or a
  sensor.
connectors:
  in:
    role: input
    link: body
    type: iso_flange
    size: 63
    gender: female
  left:
    role: output
    link: left
    type: iso_flange
    size: 63
    gender: male
    description: left shoulder flange (+y side)
  right:
    role: output
    link: right
    type: iso_flange
    size: 63
    gender: male
    description: right shoulder flange (-y side)
  top:
    role: output
    link: top
    type: iso_flange
    size: 63
    gender: male
    description: flange on top of the torso
parameters:
  height:
    type: float
    default: 0.4
    range: [0.1, 1.5]
    unit: m
    description: Height of the torso; the shoulders sit 0.05 m below its top.
  width:
    type: float
    default: 0.3
    range: [0.1, 1.0]
    unit: m
    description: Distance between the shoulder flanges.
  shoulder_angle:
    type: float
    default: 1.5707963267948966
    range: [0.0, 3.141592653589793]
    unit: rad
    description: Angle between each shoulder flange's z axis and the vertical (pi/2, the default, points the arms sideways).
  mass:
    type: float
    default: 5.0
    range: [0.5, 50.0]
    unit: kg
    description: Mass of the torso.
  color:
    type: rgba
    default: [0.55, 0.58, 0.62, 1.0]
    description: Colour of the torso.
