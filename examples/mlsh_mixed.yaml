# MLSH over planar and spatial arms at once: joint-by-joint sub-policies (as
# examples/mlsh_scara_joint.yaml) on examples/tasks/mixed_train.yaml (the paper's four
# tasks, 8 SCARAs and 8 spatial arms of 2 to 7 joints, padded to 7), each joint reading
# its Jacobian column and the end-effector error in its own frame (env.joint_frames), the
# paper's per-task masters. 80,000 environment steps (3-5 minutes on 2 cores). Over seeds
# 0-2 (benchmarks/bench_generalize.py, docs/results.md): every training task within
# 0.55 mm; zero-shot (sub-policy 0) every held-out arm and arm_6dof within 0.8 mm, the
# held-out SCARAs within 0.9 mm for 2 seeds of 3. It beat master: shared (with the same
# frames) there. examples/pretrained_universal is this config, seed 0. The world-frame
# features, or one shared master:
#   modrobot train examples/mlsh_mixed.yaml --set env.joint_frames=false
#   modrobot train examples/mlsh_mixed.yaml --master shared
# Train, then evaluate zero-shot on robots it never saw:
#   modrobot train examples/mlsh_mixed.yaml --out runs/mlsh_mixed
#   modrobot evaluate runs/mlsh_mixed --tasks examples/tasks/heldout_arms.yaml
# A robot without a master of its own runs sub-policy 0 (the unseen rule first); with
# --unseen screened the sub-policies that reach the run's own tasks held alone, the next
# of them whenever the end effector stops closing in (every held-out robot within 1 mm
# over seeds 0-2, where first leaves seed 0's held-out SCARAs 71 mm away; about 17 s of
# screening first: docs/learning.md); --unseen ik: the sub-policy nearest the
# least-squares step at each macro step:
#   modrobot control runs/mlsh_mixed examples/arm_6dof.yaml --target 0.2166 0.0059 1.1198 --unseen screened
# Robust and precise at once: the error and joint features read at the servo targets,
# a fine-tune under the perturbation model, the unseen rule screened (seeds 0-2: every
# own task and arm_6dof target within 0.85 mm, nominal and perturbed; docs/results.md):
#   modrobot train examples/mlsh_mixed.yaml --set env.observe_targets=true --out runs/targets
#   modrobot adapt runs/targets --tasks examples/tasks/mixed_train_robust.yaml --fine-tune --steps 40000 --out runs/targets_robust
#   modrobot evaluate runs/targets_robust --perturbed --unseen screened
algorithm: mlsh
tasks: tasks/mixed_train.yaml
env:
  joint_features: true
  joint_frames: true
sharing: joint
master: per_task
subpolicies: 4
macro_duration: 5
warmup: 2
joint_updates: 200
num_envs: 8
envs_per_task: 2
total_steps: 80000
max_minutes: 30
seed: 0
sub_lr: 0.002
eval_every: 2
