# expect: goals: expected at least one entry
inventory: [fixed_base, revolute, tool_flange]
goals: []
