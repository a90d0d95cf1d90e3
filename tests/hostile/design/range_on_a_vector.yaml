# expect: a range needs a number parameter
inventory:
  - fixed_base
  - {module: revolute, params: {axis: {range: [0, 1]}}}
  - tool_flange
goals: [[0.2, 0, 0.3]]
