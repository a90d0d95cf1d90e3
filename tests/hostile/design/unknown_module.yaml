# expect: did you mean 'revolute'
inventory: [fixed_base, revolut, tool_flange]
goals: [[0.2, 0, 0.3]]
