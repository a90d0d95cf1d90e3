# expect: unknown key 'goal'; did you mean 'goals'
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
goal: [[0, 0, 1]]
