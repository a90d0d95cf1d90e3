# expect: unknown key 'rotation'
inventory: [fixed_base, revolute, tool_flange]
goals: [{position: [0.2, 0, 0.3], rotation: [0, 0, 0]}]
