# @package _global_
# The EFE budget curve: the default agent (conf/agent/td7_budget.yaml) trained for 4 × the default
# budget (conf/train/default.yaml: 120k environment steps per seed), three seeds. The agent's
# exploration noise does not decay with the budget, so the first 120k steps are the default run's,
# and the report's training curves (dvclive) cover both budgets; the evaluation is at 480k.
#   dvc exp run -S experiment=budget
cases: [EFE]
train:
  seeds: [0, 1, 2]
  steps: 480000           # 4 × the default budget
  log_every: 4000         # the default's: the curve's first 120k steps are the default run's points
  checkpoint_every: 40000
