# expect: expected finite numbers within +-10000
inventory: [fixed_base, revolute, tool_flange]
goals: [[1.0e+300, 0, 0.3]]
