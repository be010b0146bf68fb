# The pipeline: raw IMU -> validated tables -> fused orientations -> reference joint angles
#   -> TD7 training per tremor case -> evaluation per case -> report.
# Per-subject stages iterate over `data.subjects`, per-case stages over `cases` (params.yaml).
# A stage's code deps are every package and top-level module of pipeline/ that it loads, whole, and
# its stage script (tests/test_stage_deps.py checks them).
stages:
  ingest:
    foreach: ${data.subjects}
    do:
      cmd: python -m pipeline.stages.ingest ${item}
      deps:
        - raw/${item}
        - pipeline/arm.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/imu
        - pipeline/stages/_cli.py
        - pipeline/stages/ingest.py
      params:
        - ingest
      outs:
        - processed/imu/${item}.parquet

  fuse:
    foreach: ${data.subjects}
    do:
      cmd: python -m pipeline.stages.fuse ${item}
      deps:
        - processed/imu/${item}.parquet
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/imu
        - pipeline/stages/_cli.py
        - pipeline/stages/fuse.py
      params:
        - fusion
      outs:
        - processed/orientation/${item}.parquet

  reference:
    foreach: ${data.subjects}
    do:
      cmd: python -m pipeline.stages.reference ${item}
      deps:
        - raw/${item}
        - processed/imu/${item}.parquet
        - processed/orientation/${item}.parquet
        - pipeline/arm.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/imu
        - pipeline/stages/_cli.py
        - pipeline/stages/reference.py
      params:
        - reference
      outs:
        - processed/reference/${item}.parquet

  # The subject's tremor from the full-rate joint angles (docs/tremor.md).
  tremor:
    foreach: ${data.subjects}
    do:
      cmd: python -m pipeline.stages.tremor ${item}
      deps:
        - raw/${item}
        - processed/imu/${item}.parquet
        - processed/orientation/${item}.parquet
        - pipeline/arm.py
        - pipeline/body.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/imu
        - pipeline/tremor
        - pipeline/stages/_cli.py
        - pipeline/stages/tremor.py
      params:
        - reference
        - tremor
        - sim.anatomy
        - sim.body
      outs:
        - processed/tremor/${item}.json

  train:
    foreach: ${cases}
    do:
      cmd: python -m pipeline.stages.train ${item}
      deps:
        - processed/reference
        - processed/tremor             # sim.tremor.source patient: the identified tremor
        - pipeline/agent
        - pipeline/arm.py
        - pipeline/body.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/io.py
        - pipeline/signal.py
        - pipeline/sim
        - pipeline/train
        - pipeline/stages/_cli.py
        - pipeline/stages/train.py
      params:
        - data
        - sim
        - agent
        - train
      outs:
        - models/${item}            # seed_<s>/ for each of train.seeds
        # last logged figures, median over the seeds; not a DVC metric (the headline is metrics/<case>.json)
        - dvclive/${item}.json:
            cache: false
      plots:
        - dvclive/${item}:           # seed_<s>/plots/metrics/**.tsv: each seed's curves
            x: step
            x_label: environment steps per seed
            title: train@${item}, training curve of each seed (dvclive)
            cache: false

  evaluate:
    foreach: ${cases}
    do:
      cmd: python -m pipeline.stages.evaluate ${item}
      deps:
        - models/${item}
        - dvclive/${item}.json      # training steps/s, reported beside the headline
        - processed/reference
        - processed/tremor
        - pipeline/agent              # the agent section is typed with the training run's (train/config.py)
        - pipeline/arm.py
        - pipeline/body.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/evaluate
        - pipeline/io.py
        - pipeline/signal.py
        - pipeline/sim
        - pipeline/train
        - pipeline/stages/_cli.py
        - pipeline/stages/evaluate.py
      params:
        - data
        - sim
        - evaluate
        - train.seeds
        - train.subjects
        - train.fallback_subjects
        - train.reference_dir
      outs:
        - evaluation/${item}        # summary.json (every statistic), episodes.csv, arm.gif
      metrics:
        - metrics/${item}.json:     # the headline, short names (docs/metrics.md)
            cache: false
      plots:
        - plots/${item}:            # <controller>.csv: one test episode of each controller
            x: t_s
            y: tremor_axis_deg
            x_label: time, s
            y_label: first tremor axis angle, deg
            title: evaluate@${item}, one test episode (TD7 first seed)
            cache: false

  # The tremor-case study (experiment=study, docs/study.md): every case of study.cases × train.seeds,
  # one instance per observation mode, trained batched in study.workers processes, then evaluated.
  study:
    foreach: ${study.observations}
    do:
      cmd: python -m pipeline.stages.study ${item}
      deps:
        - processed/reference
        - processed/tremor
        - pipeline/agent
        - pipeline/arm.py
        - pipeline/body.py
        - pipeline/config.py
        - pipeline/errors.py
        - pipeline/evaluate
        - pipeline/io.py
        - pipeline/signal.py
        - pipeline/sim
        - pipeline/study
        - pipeline/train
        - pipeline/stages/_cli.py
        - pipeline/stages/study.py
      params:
        - data
        - sim
        - agent
        - train
        - evaluate
        - study
      outs:
        - models/study/${item}
        - evaluation/study/${item}
        - plots/study/${item}
        - dvclive/study/${item}:
            cache: false
      metrics:
        - metrics/${item}:          # <case>.json: the headline of each case (docs/metrics.md)
            cache: false

  report:
    cmd: python -m pipeline.stages.report
    deps:
      - evaluation
      - plots
      - dvclive                     # the training curves (pipeline/evaluate/curves.py)
      - conf                        # the header's comparison with experiment=paper
      - processed/tremor            # the subjects' identified tremor (pipeline/tremor/section.py)
      - pipeline/agent
      - pipeline/arm.py
      - pipeline/body.py
      - pipeline/config.py
      - pipeline/errors.py
      - pipeline/evaluate
      - pipeline/io.py
      - pipeline/report.py
      - pipeline/signal.py
      - pipeline/sim
      - pipeline/study
      - pipeline/train
      - pipeline/tremor
      - pipeline/stages/_cli.py
      - pipeline/stages/report.py
    params:
      - data
      - sim
      - agent
      - train
      - evaluate
      - cases
    outs:
      - reports
