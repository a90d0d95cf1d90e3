# MLSH on the paper's four tasks: the modular SCARA with 3 and 4 joint modules, reaching
# the centres of the H and the O. Settings of Kojcev et al. (after Frans et al. 2017):
# K=4 sub-policies, macro duration N=5, warm-up W=20, joint updates U=200.
# Run: modrobot train examples/mlsh_scara.yaml --out runs/mlsh_scara
algorithm: mlsh
tasks: tasks/scara_paper.yaml
subpolicies: 4        # K
macro_duration: 5     # N
warmup: 20            # W: master-only iterations per task
joint_updates: 200    # U: joint iterations per task
num_envs: 8
envs_per_task: 2      # 4 workers, each with its own task and master
total_steps: 1600000
max_minutes: 10
seed: 0
# The rollouts act with the compiled policy, each robot's episodes run whole in one
# compiled call (docs/learning.md, "Whole episodes"): about 1.3-1.4 times the env
# steps/s of the NumPy policy. For these networks its numbers came out as NumPy's: a
# 96,000-step run ended with the same checkpoint to the bit, flat PPO after 160,000
# steps at the same final distances.
compiled_policy: true
# The updates on 2 threads: each minibatch's two halves, and the masters in two halves,
# side by side on the 2 cores (compiled parts, NumPy's sgemm on one thread each). With
# `bench_speed.py`'s `throughput()` on this config at `threads` 1 and 2 (2 rounds each,
# 2026-12-25): flat PPO 0.69 of the physics limit against 0.68 on 1, MLSH 0.65 against
# 0.61. Runs round a little otherwise on 1 and 2.
threads: 2
