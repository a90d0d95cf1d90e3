# expect: goals[0].position: expected a list of 3 numbers, got 2
inventory: [fixed_base, revolute, tool_flange]
goals: [{position: [0.2, 0]}]
