# Generated from conf/ by `python -m pipeline.config`; DVC rewrites it on `dvc exp run`.
data:
  subjects: [virtual_01]
ingest: {}
fusion: {}
reference: {}
sim:
  exo: {}
agent: {}
train: {}
evaluate: {}
seed: 0
cases: [EFE]
