# The paper's four tasks: the modular SCARA in its 3 DoF and 4 DoF configurations, each
# reaching the centre of the H and of the O of the printed H-ROS logo (base frame, metres).
name: scara_paper
description: Kojcev et al., Hierarchical Learning for Modular Robots, the four MLSH tasks.
env:
  substeps: 20          # 0.04 s control period
  action_mode: delta    # bounded increments of the joint targets
  max_delta: 0.05       # rad per control step
  max_steps: 200
  init: random          # episodes start from random joint states,
  init_range: 0.5       # uniform within 0.5 rad of the home pose
schedule: random
descriptor: true
max_dof: 6              # pad to 6 joints, so that the policy can later drive 5-6 DoF arms
# reference: the paper's final distances [mm] in simulation and on the real robot.
tasks:
  - name: 3dof_O
    robot: ../scara_3dof.yaml
    target: [0.3325683, 0.0657366, 0.3746]
    reference: {paper_sim_mm: 33.69, paper_real_mm: 31.06}
  - name: 3dof_H
    robot: ../scara_3dof.yaml
    target: [0.3305805, -0.1326121, 0.3746]
    reference: {paper_sim_mm: 60.07, paper_real_mm: 60.36}
  - name: 4dof_O
    robot: ../scara_4dof.yaml
    target: [0.3325683, 0.0657366, 0.4868]
    reference: {paper_sim_mm: 58.39, paper_real_mm: 37.02}
  - name: 4dof_H
    robot: ../scara_4dof.yaml
    target: [0.3305805, -0.1326121, 0.4868]
    reference: {paper_sim_mm: 46.83, paper_real_mm: 48.82}
