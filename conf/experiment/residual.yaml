# @package _global_
# The study with TD7 as a residual on each observation's baseline (docs/results.md, "Residual
# control"): the predictive controller with the paper observation, the classical one with the
# sensor observation. The policy's room around the baseline's command follows the case's tremor:
# ρ = 0.1 per 10 N·m of its largest peak tremor torque (each cable within ±5 % of its range where
# SFE trembles, ±2.5 % on SAA or EFE, ±1.25 % on SEIR alone). The reward pays for suppression:
# no drift term, and the interference term at the authors' code's scale (s_u = 2.5 N·m; docs/model.md §5.3), under which the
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
    reward:               # the paper form, as measured (docs/results.md), at the authors' code's scale s_u = 2.5
      form: paper
      paper:
        w_drift: 0.0
        unwanted_scale: 2.5
agent:                    # the residual as measured: no teacher, TD7's checkpoints
  bc_weight: 0.0
  use_checkpoints: true
train:
  teacher: none
  teacher_drift_weight: 0.0
