# expect: not valid UTF-8
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
name: ÿþ
