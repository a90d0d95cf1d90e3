# expect: duplicate key 'goals'
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
goals: [[0, 0, 1]]
