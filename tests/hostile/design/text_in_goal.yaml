# expect: goals[0].position: expected a list of 3 numbers, got text '1e300' in the list
inventory: [fixed_base, revolute, tool_flange]
goals: [[1e300, 0, 0.3]]
