# MLSH on the paper's four tasks, as examples/mlsh_scara.yaml, with sub-policies that act
# joint by joint on per-joint kinematic features (each joint's Jacobian column and error
# gradient): the same weights drive any joint slot, so the sub-policies carry over to arms
# with other joint counts (see docs/results.md, fast adaptation).
# Run: modrobot train examples/mlsh_scara_joint.yaml --out runs/mlsh_scara_joint
algorithm: mlsh
tasks: tasks/scara_paper.yaml
env:
  joint_features: true  # observation: + jacobian and error_gradient of every joint
sharing: joint
subpolicies: 4        # K
macro_duration: 5     # N
warmup: 2             # W: master-only iterations per task (the paper: 20; see below)
joint_updates: 200    # U: joint iterations per task
num_envs: 8
envs_per_task: 2      # 4 workers, each with its own task and master
total_steps: 1600000
max_minutes: 10
seed: 0
# Tuned for the time to precision (docs/learning.md, "The joint-by-joint config"): the
# sub-policies learn from the 3rd iteration and at 2e-3 (the paper's settings: W = 20,
# 3e-4), and evaluations run every 4 iterations. Every task within 1 mm and within 0.1
# mm after 25,600-38,400 env steps over seeds 0-2, 6.9-8.3 s from the command's start at
# worst as the machine's speed moves (`python benchmarks/bench_speed.py`, 2026-12-25,
# the updates in compiled parts; before the tuning: 112,000-144,000 and
# 160,000-176,000; each change of the update's rounding, or of the CPU's, moves the
# seeds by an evaluation or two, docs/learning.md). Every 2 iterations, as before,
# saw the same seeds within 0.1 mm at the same env steps and trained about 12 % fewer
# env steps/s (a full evaluation, 4 episodes of each task, is as much physics as two
# iterations; docs/learning.md).
sub_lr: 0.002
eval_every: 4
# Training's rollouts act with the compiled policy (numba kernels without the GIL, so the
# environments step in 2 slices), and the updates run on 2 threads (each minibatch's two
# halves and the masters' two halves side by side, in compiled parts). Both round
# differently from the NumPy policy on 1 thread (docs/learning.md, "How close training
# is to the physics").
compiled_policy: true
threads: 2
# Evaluations after the update, not beside the next collection: the collection, in 2
# slices, keeps both cores busy, and an evaluation beside it slowed it by more than the
# evaluation takes alone (about 3 % more env steps/s without; the same numbers).
overlap_eval: false
# The periodic evaluations screened at 1 mm: one episode of the task farthest at the
# last evaluation first (it must end within 4 mm), then its other episodes (all within 1
# mm on average), and the other tasks' only then. An evaluation within 1 mm passes both,
# so the run is seen within 1 mm and 0.1 mm at the same iterations with the same
# numbers; until then an evaluation costs one task's episodes at most, and after one
# within 1 mm the next runs unscreened (docs/learning.md, "Screened evaluations").
eval_screen_mm: 1.0
# No standard deviation floor on the observation statistics (the default 0.5 is for runs
# with spatial arms, whose axes vary where planar ones are constant): to 1 mm it took
# 25,600-44,800 env steps with it and 25,600-35,200 without, seeds 0-2 (2026-12-23, load
# 1.6-2.6), 22,400-28,800 before the floor existed. `modrobot adapt` gives a run's
# statistics the adapted run's floor, so runs of this config adapt to spatial arms as
# with it (docs/learning.md, the normalizer's floor).
obs_std_floor: 0.0
