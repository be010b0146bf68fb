# @package _global_
# The paper's study on a CPU budget: all 15 tremor cases × 3 seeds × both observation modes (the
# paper's and the one a worn device can have), with the default agent, budget and actuator layout,
# evaluated on the test ranges against oracle, classical and no exoskeleton (docs/study.md):
#   dvc exp run -S experiment=study
# The per-case stages train nothing (cases: []): the study trains every case itself, batched.
cases: []
study:
  observations: [paper, sensor]
evaluate:                 # beside the default baselines: the classical controller's predictor on the paper observation
  controllers: [td7, none, oracle, classical, predictive]
