# expect: expected positive sizes
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
obstacles: [{shape: box, size: [1, -1, 1]}]
