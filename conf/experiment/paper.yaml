# @package _global_
# The paper's full budget (a GPU or a cluster): all 15 tremor cases, 6e6 steps each, the paper's
# agent, actuator layout and reward weights.
defaults:
  - override /agent: td7_paper
  - override /sim/exo: paper

cases: [SFE, SAA, SEIR, EFE, SFE-SAA, SFE-SEIR, SFE-EFE, SAA-SEIR, SAA-EFE, SEIR-EFE,
        SFE-SAA-SEIR, SFE-SAA-EFE, SFE-SEIR-EFE, SAA-SEIR-EFE, SFE-SAA-SEIR-EFE]
evaluate:
  episodes_per_recording: 100  # the paper: 100 episodes × every movement × the 15 cases
train:
  steps: 6000000          # the paper: 6e6 environment steps per tremor case
  num_envs: 8             # one copy per reference movement recording, as the paper's 8
  checkpoint_every: 250000
  log_every: 20000
  device: auto            # a GPU when present
sim:
  env:
    reward:               # the paper's reward form and weights (eq. 12)
      form: paper
      paper:
        w_force: 0.05
        w_unwanted: 0.5
        unwanted_scale: 2.5
        w_drift: 0.0      # no drift term in the paper
