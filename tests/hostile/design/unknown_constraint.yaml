# expect: unknown key 'maxmass'; did you mean 'max_mass'
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
constraints: {maxmass: 3}
