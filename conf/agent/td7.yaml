# TD7 (Fujimoto et al. 2023) as published: the values of TD7Config (pipeline/agent/config.py: types and checks).
# Endrei et al.'s changes are the switches below; conf/agent/td7_paper.yaml sets them (agent=td7_paper).
# Actions in [-1, 1]; noise in action units.
zs_dim: 256
encoder_hidden: 256
critic_hidden: 256
actor_hidden: 256
lr: 3.0e-4
weight_decay: 0.0
discount: 0.99
target_update_interval: 250     # gradient updates between hard target copies
policy_update_interval: 2
updates_per_transition: 1.0     # gradient updates per transition collected
lap_alpha: 0.4
lap_min_priority: 1.0
buffer_size: 1000000            # used when per_group_replay is false
batch_size: 256                 # used when per_group_replay is false
per_group_replay: false         # paper: one LAP sub-buffer per movement
group_capacity: 250000          # transitions per sub-buffer
batch_per_group: 128            # samples from each sub-buffer per update
exploration_noise: 0.1
noise_type: gaussian            # gaussian | pink
pink_beta: 1.0
target_policy_noise: 0.2
target_noise_clip: 0.5
noise_decay: false              # paper: both noises decay linearly to 0 over the training budget
start_steps: 25000              # random-action transitions before training (the teacher's, with train.teacher)
bc_weight: 0.0                  # λ of the behaviour-cloning term λ·mean (π(s) − a_teacher)² (ours; needs train.teacher)
bc_anneal_steps: 0              # transitions per seed over which λ falls linearly to bc_floor·λ (0: constant)
bc_floor: 0.0
demo_noise: 0.1                 # std of the noise on the teacher's actions while it acts (the warm-up)
use_checkpoints: true
checkpoint_reset_weight: 0.9
steps_before_checkpointing: 750000
max_eps_early: 1
max_eps_late: 20
