# Robust and precise at once: examples/pretrained_universal (examples/mlsh_mixed.yaml,
# seed 0, 80,000 steps, trained on the nominal robots) fine-tuned under the reality-gap
# perturbation model (examples/tasks/mixed_train_robust.yaml: the same 20 tasks, every
# episode new servo gains and damping, link masses, observation noise and one control
# step of latency) for 40,000 more steps: sub-policies, critic and normalization trained
# on, fresh per-task masters. What breaks a nominal run under the model is the latency
# (it oscillates); this keeps it as precise nominal and cuts the perturbed error by an
# order of magnitude (seeds 0-2, docs/learning.md, "The reality gap"; the same as
#   modrobot adapt RUN --tasks examples/tasks/mixed_train_robust.yaml --fine-tune --steps 40000
# from any run of examples/mlsh_mixed.yaml). Then:
#   modrobot train examples/mlsh_mixed_robust.yaml --out runs/mlsh_mixed_robust
#   modrobot evaluate runs/mlsh_mixed_robust --perturbed
algorithm: mlsh
tasks: tasks/mixed_train_robust.yaml
init_from: pretrained_universal
freeze_subpolicies: false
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
total_steps: 40000
max_minutes: 30
seed: 0
sub_lr: 0.002
eval_every: 2
