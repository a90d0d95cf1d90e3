# expect: base.rpy: expected a list of 3 numbers
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
base: {rpy: 1.5}
