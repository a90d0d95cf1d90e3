# expect: unknown key 'manipulabilty'; did you mean 'manipulability'
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
objective: {manipulabilty: 1}
