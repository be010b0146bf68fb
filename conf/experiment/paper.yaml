# @package _global_
# The paper's environment through the study, on the CPU budget: its 80-value observation (three
# tremor-torque samples, the paper's blocks: ObservationConfig.paper()), its reward form and weights
# (eq. 12-17 as repaired, docs/model.md §5), its actuator layout and its changes to TD7 (weight decay,
# one replay per movement group, decaying pink exploration noise), with the default agent's network
# sizes and budget and no teacher: 15 cases × 3 seeds, paper observation, against the baselines:
#   dvc exp run -S experiment=paper
# The paper's full size (300/320-wide networks, 6e6 steps per case) is experiment=paper_full.
defaults:
  - /experiment/study
  - override /sim/exo: paper
  - _self_

study:
  observations: [paper]
sim:
  env:
    observation:          # ObservationConfig.paper(): 80 values with the paper's 6 cables
      mode: paper
      force_history: 3
      tremor_history: 3
      pose_history: 2
      slow_torque: false
      tremor_estimate: false
    reward:               # the paper's reward form and weights (eq. 12)
      form: paper
      paper:
        w_force: 0.05
        w_unwanted: 0.5
        unwanted_scale: 2.5   # the authors' code's (F_e + F_s)/4/n_a; eq. 17 prints (F_e + F_s)/2 = 30 (§5)
        w_drift: 0.0      # no drift term in the paper
agent:                    # the paper's changes to TD7 (docs/model.md §6), at the default sizes
  weight_decay: 1.0e-7
  per_group_replay: true
  batch_per_group: 32     # 4 movement groups × 32 = the default agent's batch of 128
  noise_decay: true
  noise_type: pink
  pink_beta: 1.0
  bc_weight: 0.0          # no teacher: the paper's agent learns from its reward alone
train:
  teacher: none
  teacher_drift_weight: 0.0
