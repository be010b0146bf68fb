# Training budget and machinery (pipeline/train/config.py: TrainConfig: types and checks; the values are here).
# Every seed trains its own agent on its own environment copies, all seeds of a case in one process
# as one batched agent. Steps are per seed, environment steps summed over the vector environment's
# copies. The default budget is sized with the small agent of conf/agent/td7_budget.yaml: ≈ 30k
# gradient updates per seed, a few minutes of one CPU core (bench/training.py prints the figures).
seeds: [0, 1, 2]      # training seeds: models/<case>/seed_<s>/, dvclive/<case>/seed_<s>/
steps: 120000
num_envs: 16
checkpoint_every: 20000
log_every: 4000
threads: 1            # torch threads; 1 measured fastest for these networks on a shared 2-core CPU
device: auto          # auto | cpu | cuda
# the references trained and evaluated on: subject names (empty: data.subjects), or auto: the
# patient's own movements (sim.tremor.patient) where it has arm sensors, else the first of
# fallback_subjects in data.subjects (experiment=patient: virtual_02's own; wrist_patient: virtual_01)
subjects: [virtual_01]
fallback_subjects: [endrei2025, virtual_01]  # the paper's recordings where imported (make import-endrei), else virtual_01
reference_dir: processed/reference
ranges: train
assignment: cyclic    # every seed's env i plays the same recordings: the seeds' update bursts coincide
teacher: oracle       # none | oracle | classical | predictive | baseline: its actions label the replay (agent.bc_weight)
teacher_drift_weight: 0.05  # the oracle teacher's slow-torque balance β (N·m² per deg²): less deviation for a little less suppression
generic_baseline: false  # also train the seeds on the generic tremor ranges (models/<case>/generic/; experiment=patient)
