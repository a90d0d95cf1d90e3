# Held-out generated robots for fast adaptation: 4 SCARA arms sampled from the family
# (seed 100; training never saw them), each reaching random targets reachable from joint
# values within 0.5 rad of home (the region the training episodes start in).
name: family_heldout
env: {substeps: 20, action_mode: delta, max_delta: 0.05, max_steps: 200, init: random, init_range: 0.5}
schedule: random
descriptor: true
max_dof: 6
tasks:
  - {family: ../families/scara.yaml, n: 4, seed: 100, name: heldout, target: {random_around_home: 0.5}}
