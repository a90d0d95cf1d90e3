# expect: unknown key 'ranges'; did you mean 'range'
inventory:
  - fixed_base
  - {module: link, params: {length: {ranges: [0.1, 0.2]}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
