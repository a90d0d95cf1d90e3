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
warmup: 20            # W: master-only iterations per task
joint_updates: 200    # U: joint iterations per task
num_envs: 8
envs_per_task: 2      # 4 workers, each with its own task and master
total_steps: 1600000
max_minutes: 10
seed: 0
