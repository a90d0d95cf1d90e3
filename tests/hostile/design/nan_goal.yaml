# expect: expected finite numbers
inventory: [fixed_base, revolute, tool_flange]
goals: [[.nan, 0, 0.3]]
