# Joint-by-joint MLSH (as examples/mlsh_scara_joint.yaml) over a robot family: the paper's
# four tasks and 8 generated SCARA arms; its sub-policies then adapt to held-out arms of
# the same family (examples/adapt/family_heldout.yaml).
# Run: modrobot train examples/mlsh_scara_family.yaml --out runs/mlsh_scara_family
algorithm: mlsh
tasks: tasks/scara_family_train.yaml
env:
  joint_features: true  # also for the task sets it adapts to
sharing: joint
subpolicies: 4
macro_duration: 5
warmup: 20
joint_updates: 200
num_envs: 8
envs_per_task: 2
total_steps: 1600000
max_minutes: 10
seed: 0
