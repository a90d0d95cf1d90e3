# expect: name: expected one line of at most 200 characters
name: "two\nlines"
inventory: [fixed_base, revolute, tool_flange]
goals: [[0.2, 0, 0.3]]
