# expect: step: expected a positive number, got -0.1
inventory:
  - fixed_base
  - {module: link, params: {length: {range: [0.1, 0.5], step: -0.1}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
