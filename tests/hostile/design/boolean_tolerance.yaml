# expect: tolerance: expected a number, got a boolean
inventory: [fixed_base, revolute, tool_flange]
goals: [{position: [0.2, 0, 0.3], tolerance: true}]
