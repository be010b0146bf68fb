# Hydra root config. `params.yaml` is its composition (python -m pipeline.config);
# DVC recomposes it on `dvc exp run -S key=value` / `-S group=option`.
defaults:
  - data: default
  - ingest: default
  - fusion: default
  - reference: default
  - tremor: default
  - sim: default
  - agent: td7_budget
  - train: default
  - evaluate: default
  - study: default
  - _self_
  - experiment: null

# Tremor cases trained and evaluated, one stage instance each: tremor axes joined by '-'
# (SFE, SAA, SEIR, EFE; docs/model.md §4 lists the 15 combinations). experiment=paper runs all 15.
cases: [EFE]

# Multirun (python -m pipeline.sweep -m ...): job outputs under the directory the sweep started in.
hydra:
  sweep:
    dir: ${hydra.runtime.cwd}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
