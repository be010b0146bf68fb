# @package _global_
# Tiny budgets for the DVC-level tests (tests/pipeline/): `python -m pipeline.config experiment=smoke`,
# or `-S experiment=smoke` on `dvc exp run` (DVC recomposes params.yaml from conf/ with only the -S
# overrides, so an experiment based on this set must name it again).
# The data stages keep their defaults: they take seconds on the shipped virtual subject.
cases: [EFE]   # one tremor case

# PLACEHOLDERS (lead): the tiny training and evaluation budgets go here once those stages run,
# e.g. train: {steps: ..., num_envs: ..., checkpoint_every: ...}, evaluate: {episodes_per_recording: 1}.
train: {}
evaluate: {}
