# expect: count: expected at most 100
inventory: [fixed_base, {module: revolute, count: 1000000000000}, tool_flange]
goals: [[0.2, 0, 0.3]]
