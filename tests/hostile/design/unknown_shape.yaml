# expect: did you mean 'box'
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
obstacles: [{shape: boxx, size: [1, 1, 1]}]
