# Training budget and machinery (pipeline/train/config.py: TrainConfig; defaults equal this file).
# Steps are environment steps summed over the vector environment's copies. The default budget is
# sized with the small agent of conf/agent/td7_budget.yaml: ≈ 30k gradient updates, a few minutes
# of one CPU core (bench/training.py prints the figures).
steps: 120000
num_envs: 16
checkpoint_every: 20000
log_every: 4000
threads: 1            # torch threads; 1 measured fastest for these networks on a shared 2-core CPU
device: auto          # auto | cpu | cuda
subjects: []          # empty: data.subjects
reference_dir: processed/reference
ranges: train
