# expect: a step needs a range
inventory:
  - fixed_base
  - {module: link, params: {length: {choice: [0.1, 0.2], step: 0.1}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
