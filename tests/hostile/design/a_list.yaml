# expect: expected a mapping, got a list
- inventory
- goals
