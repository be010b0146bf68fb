# A SLURM cluster through submitit: `python -m pipeline.sweep -m hydra/launcher=slurm ...`.
# Adjust partition/account to your cluster; each job trains and evaluates one configuration.
defaults:
  - submitit_slurm
  - _self_
partition: gpu
timeout_min: 720
cpus_per_task: 4
gpus_per_node: 1
tasks_per_node: 1
mem_gb: 16
nodes: 1
array_parallelism: 32
setup:
  - export OMP_NUM_THREADS=1
