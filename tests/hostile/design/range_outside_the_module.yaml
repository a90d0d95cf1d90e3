# expect: inventory[1].params.length.range[0]: expected a number in [0.01, 2] m, got 0
inventory:
  - fixed_base
  - {module: link, params: {length: {range: [0, 0.5]}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
