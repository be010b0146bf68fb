# The method's agent, TD7 sized for the default training budget (conf/train/default.yaml: 120k
# environment steps, a few minutes of one CPU core): small networks and batch, a faster learning
# rate, a short horizon (the reward pays each step for the tremor it removes), a short warm-up, one
# update per 4 transitions; and the behaviour-cloning term towards the teacher's actions
# (train.teacher), constant, with no TD7 checkpoints (the policy of the last update acts).
# Everything else is the original TD7 (td7.yaml).
defaults:
  - td7
  - _self_
zs_dim: 32
encoder_hidden: 32
critic_hidden: 32
actor_hidden: 32
batch_size: 128
lr: 1.0e-3
discount: 0.5
start_steps: 4000
updates_per_transition: 0.25
bc_weight: 3.0           # λ of λ·mean (π(s) − a_teacher)²: the teacher's actions label every transition
use_checkpoints: false
