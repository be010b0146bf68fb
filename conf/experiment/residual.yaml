# @package _global_
# The study with TD7 as a residual on each observation's baseline (docs/results.md, "Residual
# control"): the predictive controller with the paper observation, the classical one with the
# sensor observation; the policy moves each cable within ±5 % of its range around the baseline's
# command (residual_scale 0.1), and the reward's drift term is on the arm's slow deviation:
#   dvc exp run -S experiment=residual
defaults:
  - /experiment/study
  - _self_
sim:
  env:
    residual: baseline
    residual_scale: 0.1
    drift: deviation
