# expect: tolerance: expected a positive number, got 0
inventory: [fixed_base, revolute, tool_flange]
goals: [{position: [0.2, 0, 0.3], tolerance: 0}]
