# The paper's four tasks, trained under the reality-gap perturbation model: every episode
# draws new servo gains and damping, link masses, observation noise and one step of
# latency (modrobot.learning.Perturbation's defaults). Same tasks, targets and padding as
# scara_paper.yaml.
name: scara_paper_robust
description: The paper's four MLSH tasks, with domain randomization.
env:
  substeps: 20
  action_mode: delta
  max_delta: 0.05
  max_steps: 200
  init: random
  init_range: 0.5
schedule: random
descriptor: true
max_dof: 6
perturbation: true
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
