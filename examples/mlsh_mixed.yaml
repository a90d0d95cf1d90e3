# MLSH over planar and spatial arms at once: the joint-by-joint config of
# examples/mlsh_scara_joint.yaml on examples/tasks/mixed_train.yaml (the paper's four
# tasks, 8 SCARAs and 8 spatial arms of 2 to 7 joints, padded to 7). Evaluate the result
# zero-shot on robots it never saw:
#   modrobot train examples/mlsh_mixed.yaml --out runs/mlsh_mixed
#   modrobot evaluate runs/mlsh_mixed --tasks examples/tasks/heldout_arms.yaml
algorithm: mlsh
tasks: tasks/mixed_train.yaml
env:
  joint_features: true
sharing: joint
subpolicies: 4
macro_duration: 5
warmup: 2
joint_updates: 200
num_envs: 8
envs_per_task: 2
total_steps: 3000000
max_minutes: 30
seed: 0
sub_lr: 0.002
eval_every: 2
