# expect: an angle tolerance needs an orientation
inventory: [fixed_base, revolute, tool_flange]
goals: [{position: [0.2, 0, 0.3], angle_tolerance: 0.1}]
