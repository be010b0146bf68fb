# @package _global_
# The paper as written, at its full size (a GPU or a cluster; docs/scale-out.md): experiment=paper's
# environment (observation, reward, actuator layout) with the paper's TD7 (300/320 wide, 8 × 128
# batches, one group replay per movement, decaying pink noise) and budget, all 15 tremor cases as
# per-case stages, 6e6 environment steps each, 100 evaluation episodes per recording.
defaults:
  - /experiment/paper
  - override /agent: td7_paper
  - _self_

cases: [SFE, SAA, SEIR, EFE, SFE-SAA, SFE-SEIR, SFE-EFE, SAA-SEIR, SAA-EFE, SEIR-EFE,
        SFE-SAA-SEIR, SFE-SAA-EFE, SFE-SEIR-EFE, SAA-SEIR-EFE, SFE-SAA-SEIR-EFE]
study:
  observations: []        # the per-case stages, not the study
evaluate:
  episodes_per_recording: 100  # the paper: 100 episodes × every movement × the 15 cases
  controllers: [td7, none, oracle, classical]
train:
  steps: 6000000          # the paper: 6e6 environment steps per tremor case
  num_envs: 8             # one copy per reference movement recording, as the paper's 8
  checkpoint_every: 250000
  log_every: 20000
  device: auto            # a GPU when present
agent:
  batch_per_group: 128    # the paper's 8 × 128 (experiment=paper: the default agent's batch of 128 over the groups)
