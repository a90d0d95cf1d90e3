# Two goals in the x-z plane for an arm of generic modules: which joints and tubes, and
# how long, reach both with the least mass?
name: planar_reach
description: Reach two points in front of the pedestal with the lightest arm.
base: {position: [0, 0, 0]}
inventory:
  - {module: fixed_base, params: {height: 0.1}}
  - {module: revolute, count: 3, params: {axis: {choice: [[0, 0, 1], [0, 1, 0], [0, -1, 0]]}}}
  - {module: link, count: 2, params: {length: {range: [0.1, 0.3], step: 0.1}}}
  - {module: tool_flange, params: {length: 0.05}}
goals:
  - [0.35, 0.0, 0.35]
  - [0.25, 0.15, 0.2]
constraints: {max_dof: 3, collisions: false}
objective: {mass: 1.0, modules: 0.05}
