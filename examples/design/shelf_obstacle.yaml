# Point the tool straight down at two places behind a shelf board hanging in front of the
# pedestal, with the generic modules: the board is an obstacle no goal pose may touch.
name: shelf_obstacle
description: Two top-down picks behind a shelf board, from a pedestal.
base: {position: [0, 0, 0]}
inventory:
  - {module: fixed_base, params: {height: 0.1}}
  - {module: revolute, count: 4, params: {axis: {choice: [[0, 0, 1], [0, 1, 0]]}}}
  - {module: link, count: 2, params: {length: {choice: [0.2, 0.3]}}}
  - {module: tool_flange, params: {length: 0.05}}
goals:
  - {position: [0.38, 0.0, 0.12], rpy: [3.1416, 0, 0], tolerance: 0.002, angle_tolerance: 0.05}
  - {position: [0.3, 0.0, 0.12], rpy: [3.1416, 0, 0], tolerance: 0.002, angle_tolerance: 0.05}
obstacles:
  - {shape: box, size: [0.06, 0.5, 0.02], position: [0.2, 0, 0.28]}
constraints: {max_dof: 4, collisions: true, torque_margin: 1.5}
objective: {mass: 1.0, modules: 0.05}
