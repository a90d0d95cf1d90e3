# expect: choice: expected a non-empty list of values
inventory:
  - fixed_base
  - {module: link, params: {length: {choice: []}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
