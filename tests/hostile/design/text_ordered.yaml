# expect: ordered: expected true or false
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
ordered: yes please
