# The pipeline: raw IMU -> validated tables -> fused orientations -> reference joint angles
#   -> TD7 training per tremor case -> evaluation per case -> report.
# Per-subject stages iterate over `data.subjects`, per-case stages over `cases` (params.yaml).
stages:
  ingest:
    foreach: ${data.subjects}
    do:
      cmd: python -m pipeline.stages.ingest ${item}
      deps:
        - raw/${item}
        - pipeline/imu/formats.py
        - pipeline/imu/validate.py
        - pipeline/imu/ingest.py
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
        - pipeline/imu/ekf.py
        - pipeline/imu/fusion.py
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
        - pipeline/imu/formats.py
        - pipeline/imu/calibration.py
        - pipeline/imu/joint_angles.py
        - pipeline/imu/reference.py
        - pipeline/imu/resample.py
        - pipeline/stages/reference.py
      params:
        - reference
      outs:
        - processed/reference/${item}.parquet

  train:
    foreach: ${cases}
    do:
      cmd: python -m pipeline.stages.train ${item}
      deps:
        - processed/reference
        - pipeline/arm.py
        - pipeline/sim
        - pipeline/agent
        - pipeline/train
        - pipeline/stages/train.py
      params:
        - seed
        - data
        - sim
        - agent
        - train
      outs:
        - models/${item}
      metrics:
        - dvclive/${item}/metrics.json:
            cache: false
      plots:
        - dvclive/${item}/plots/metrics:
            x: step
            cache: false

  evaluate:
    foreach: ${cases}
    do:
      cmd: python -m pipeline.stages.evaluate ${item}
      deps:
        - models/${item}
        - processed/reference
        - pipeline/arm.py
        - pipeline/sim
        - pipeline/evaluate
        - pipeline/stages/evaluate.py
      params:
        - seed
        - data
        - sim
        - evaluate
        - train.subjects
        - train.reference_dir
      outs:
        - evaluation/${item}
      metrics:
        - metrics/${item}.json:
            cache: false
      plots:
        - plots/${item}:
            x: step
            cache: false

  # Reads metrics/<case>.json beside evaluation/<case>/ (written together by evaluate@<case>).
  report:
    cmd: python -m pipeline.stages.report
    deps:
      - evaluation
      - plots
      - pipeline/evaluate
      - pipeline/stages/report.py
    params:
      - cases
      - evaluate
    outs:
      - reports
    metrics:
      - metrics/summary.json:
          cache: false
