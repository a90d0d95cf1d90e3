# expect: unsupported YAML
inventory: !!python/object/apply:os.system [echo hi]
goals: [[0, 0, 1]]
