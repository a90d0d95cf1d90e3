# expect: torque_margin: expected a positive number, got 0
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
constraints: {torque_margin: 0}
