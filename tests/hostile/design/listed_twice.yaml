# expect: module 'revolute' is listed twice
inventory: [fixed_base, revolute, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
