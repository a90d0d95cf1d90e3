# expect: choice[1]: expected a number in [0.01, 2] m, got text 'long'
inventory:
  - fixed_base
  - {module: link, params: {length: {choice: [0.1, long]}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
