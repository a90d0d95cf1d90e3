# Held-out robots of examples/families/arm.yaml: 12 arms of seed 100 (mixed_train.yaml
# trains on seed 0), each reaching random targets reachable from joint values within
# 0.5 rad of home. For zero-shot evaluation and fast adaptation:
#   modrobot evaluate RUN --tasks examples/tasks/heldout_arms.yaml
name: heldout_arms
env:
  substeps: 20
  action_mode: delta
  max_delta: 0.05
  max_steps: 200
  init: random
  init_range: 0.5
  joint_features: true
schedule: random
descriptor: true
max_dof: 7
tasks:
  - {family: ../families/arm.yaml, n: 12, seed: 100, name: heldout_arm, target: {random_around_home: 0.5}}
