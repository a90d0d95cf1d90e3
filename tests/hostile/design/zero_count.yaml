# expect: count: expected an integer >= 1, got 0
inventory: [fixed_base, {module: revolute, count: 0}, tool_flange]
goals: [[0.2, 0, 0.3]]
