# expect: obstacles[0].size: expected a list of 1 numbers
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
obstacles: [{shape: sphere, size: [1, 1, 1]}]
