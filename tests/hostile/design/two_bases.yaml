# expect: a robot has one base
inventory: [{module: fixed_base, count: 2}, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
