# expect: expected at least one tool module in the inventory
inventory: [fixed_base, revolute]
goals: [[0.2, 0, 0.3]]
