"""The tremor-case study: every tremor case × observation mode × training seed, against the baselines.

``config`` (the ``study:`` section), ``run`` (train every case of one observation mode in batched
worker processes, then evaluate them), ``collect`` (read a study's or a sweep's evaluations back),
``report`` (the study's tables and figures). Guide: docs/study.md.
"""
