# expect: expected min_dof <= max_dof (2), got 5
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
constraints: {max_dof: 2, min_dof: 5}
