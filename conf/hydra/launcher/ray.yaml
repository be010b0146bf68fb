# A Ray cluster: `python -m pipeline.sweep -m hydra/launcher=ray hydra.launcher.ray.init.address=HOST:PORT ...`
# (address null starts a local Ray instance). One CPU per job by default.
defaults:
  - ray
  - _self_
ray:
  init:
    address: null
  remote:
    num_cpus: 1
