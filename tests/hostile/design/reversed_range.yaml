# expect: expected [lo, hi] with lo <= hi
inventory:
  - fixed_base
  - {module: link, params: {length: {range: [0.5, 0.1]}}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
