# A 6 DoF arm from generic modules: yaw, shoulder, elbow, and a roll-pitch-roll wrist.
name: arm_6dof
description: Six revolute modules on a pedestal, with two tubes and a tool flange.
modules:
  - {module: fixed_base, height: 0.12}
  - {module: revolute, id: shoulder_yaw, axis: [0, 0, 1], offset: [0, 0, 0.04], out_offset: [0, 0, 0.06]}
  - {module: revolute, id: shoulder_pitch, axis: [0, 1, 0], offset: [0, 0, 0.04], out_offset: [0, 0, 0.04]}
  - {module: link, length: 0.30}
  - {module: revolute, id: elbow, axis: [0, 1, 0], offset: [0, 0, 0.04], out_offset: [0, 0, 0.04]}
  - {module: link, length: 0.25, radius: 0.025}
  - {module: revolute, id: wrist_roll, axis: [0, 0, 1], offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
  - {module: revolute, id: wrist_pitch, axis: [0, 1, 0], offset: [0, 0, 0.03], out_offset: [0, 0, 0.03], radius: 0.03, mass: 0.4}
  - {module: revolute, id: wrist_yaw, axis: [0, 0, 1], offset: [0, 0, 0.03], out_offset: [0, 0, 0.02], radius: 0.025, mass: 0.3}
  - {module: tool_flange, length: 0.06}
