# expect: expected at least one base module in the inventory
inventory: [revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
