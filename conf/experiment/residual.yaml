# @package _global_
# The study with TD7 as a residual on each observation's baseline (docs/results.md, "Residual
# control"): the predictive controller with the paper observation, the classical one with the
# sensor observation. The policy's room around the baseline's command follows the case's tremor:
# ρ = 0.1 per 10 N·m of its largest peak tremor torque (each cable within ±5 % of its range where
# SFE trembles, ±2.5 % on SAA or EFE, ±1.25 % on SEIR alone). The reward pays for suppression:
# no drift term, and the interference term at the paper's scale (s_u = 2.5 N·m), under which the
# baseline's suppression earns more than zero force on every single axis:
#   dvc exp run -S experiment=residual
defaults:
  - /experiment/study
  - _self_
sim:
  env:
    residual: baseline
    residual_scale: 0.1
    residual_tremor_ref: 10.0
    reward:               # the paper form, as measured (docs/results.md)
      form: paper
      paper:
        w_drift: 0.0
        unwanted_scale: 2.5
