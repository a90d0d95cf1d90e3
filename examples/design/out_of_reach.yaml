# A task no design of this inventory can do: the goal is 1.5 m away and the longest arm
# the modules make reaches about 1 m. modrobot design says so, naming reach[0].
name: out_of_reach
description: A goal beyond every arm the inventory builds.
inventory:
  - {module: fixed_base, params: {height: 0.1}}
  - {module: revolute, count: 2, params: {axis: {choice: [[0, 0, 1], [0, 1, 0]]}}}
  - {module: link, count: 2, params: {length: {choice: [0.2, 0.3]}}}
  - tool_flange
goals:
  - [1.2, 0.0, 0.9]
