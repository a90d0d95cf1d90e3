# Spatial arms of 3 to 7 generic revolute modules on a pedestal: a base yaw, a shoulder
# (pitch or roll) with its upper arm, 0 to 2 more joints each with a link (an elbow or a
# forearm roll), and one of three wrists (pitch; pitch-roll; roll-pitch-roll), then a tool
# flange. Joint axes are drawn among the module's z (roll along the arm), y and x (pitch);
# link lengths and the pedestal's height are drawn too. At home every arm points up.
name: arm
description: Spatial arms of 3 to 7 generic revolute modules (random axes, links, wrists).
targets_per_robot: 8
modules:
  - {module: fixed_base, height: {uniform: [0.08, 0.16]}}
  - {module: revolute, axis: [0, 0, 1], offset: [0, 0, 0.04], out_offset: [0, 0, 0.06]}
  - {module: revolute, axis: {choice: [[0, 1, 0], [1, 0, 0]]}, offset: [0, 0, 0.04], out_offset: [0, 0, 0.04]}
  - {module: link, length: {uniform: [0.18, 0.32]}}
  - repeat: [0, 2]
    choose:
      - - {module: revolute, axis: {choice: [[0, 1, 0], [1, 0, 0], [0, 0, 1]]}, offset: [0, 0, 0.04], out_offset: [0, 0, 0.04]}
        - {module: link, length: {uniform: [0.12, 0.28]}, radius: 0.025}
  - repeat: 1
    choose:
      - - {module: revolute, axis: {choice: [[0, 1, 0], [1, 0, 0]]}, offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
      - - {module: revolute, axis: {choice: [[0, 1, 0], [1, 0, 0]]}, offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
        - {module: revolute, axis: [0, 0, 1], offset: [0, 0, 0.03], out_offset: [0, 0, 0.02], radius: 0.025, mass: 0.3}
      - - {module: revolute, axis: [0, 0, 1], offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
        - {module: revolute, axis: [0, 1, 0], offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
        - {module: revolute, axis: [0, 0, 1], offset: [0, 0, 0.03], out_offset: [0, 0, 0.02], radius: 0.025, mass: 0.3}
  - {module: tool_flange, length: 0.06}
