# expect: objective.mass: expected a number >= 0, got -1
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
objective: {mass: -1}
