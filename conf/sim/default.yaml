defaults:
  - exo: paper
  - _self_
