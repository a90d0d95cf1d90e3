# expect: inventory[1].params.lenght: module 'link': unknown parameter 'lenght'; did you mean 'length'
inventory:
  - fixed_base
  - {module: link, params: {lenght: 0.3}}
  - revolute
  - tool_flange
goals: [[0.2, 0, 0.3]]
