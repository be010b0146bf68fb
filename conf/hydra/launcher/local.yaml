# Parallel jobs on this machine (joblib processes): `python -m pipeline.sweep -m hydra/launcher=local ...`
defaults:
  - joblib
  - _self_
n_jobs: 2
