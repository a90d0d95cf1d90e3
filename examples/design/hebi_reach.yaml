# A HEBI X-series arm for three points on a table: which actuators, links and brackets of
# a small kit, and how long the links (cut to 5 cm steps), reach them with the least mass?
name: hebi_reach
description: Three table points for an arm built from a HEBI X5 kit.
base: {position: [0, 0, 0]}
inventory:
  - hebi_base
  - {module: hebi_x5_9, count: 2}
  - {module: hebi_x5_4, count: 1}
  - {module: hebi_x5_light_bracket, params: {mount: {choice: [left, right]}}}
  - {module: hebi_x5_link, count: 2, params: {extension: {range: [0.15, 0.35], step: 0.05}}}
  - hebi_end_effector
goals:
  - [0.35, 0.0, 0.05]
  - [0.25, 0.2, 0.1]
  - [0.2, -0.25, 0.05]
constraints: {max_dof: 3, collisions: false, torque_margin: 1.2}
objective: {mass: 1.0, modules: 0.02}
