"""Stage reference: fused orientations (or imported truth angles) -> processed/reference/<subject>.parquet.

    python -m pipeline.stages.reference <subject> [--params params.yaml]

One row per simulation step (reference.rate_hz): subject, recording, movement, take, step, t (s),
SFE_deg, SAA_deg, SEIR_deg, EFE_deg, FPS_deg (pipeline/arm.py conventions). The source is
subject.yaml's ``reference_source`` unless reference.source overrides it: ``imu`` calibrates the
sensors and decomposes segment orientations (pipeline.imu.reference), ``truth`` resamples
raw/<subject>/*.truth.csv.
"""

from __future__ import annotations

import argparse
import logging
import sys

from pipeline.config import load_typed
from pipeline.imu.reference import ReferenceConfig, read_table, reference_from_imu, reference_from_truth, reference_source
from pipeline.io import write_parquet
from pipeline.stages import _cli

log = logging.getLogger("pipeline.reference")


def reference(args: argparse.Namespace) -> None:
    cfg = load_typed(ReferenceConfig, "reference", args.params)
    cfg.check(args.params)
    raw_dir = args.raw / args.subject
    subject_yaml = raw_dir / "subject.yaml"
    source = reference_source(cfg, subject_yaml)
    if source == "truth":
        table, meta = reference_from_truth(args.subject, raw_dir, cfg)
    else:
        imu_path = args.imu / f"{args.subject}.parquet"
        ori_path = args.orientation / f"{args.subject}.parquet"
        imu, imu_meta = read_table(imu_path)
        ori, ori_meta = read_table(ori_path)
        table, meta = reference_from_imu(args.subject, imu, imu_meta, ori, ori_meta, subject_yaml, cfg, imu_path, ori_path)
    out = args.out / f"{args.subject}.parquet"
    write_parquet(table, out, meta)
    log.info("%s: %d recordings, %d steps at %g Hz from %s -> %s", args.subject, table["recording"].nunique(), len(table), cfg.rate_hz, source, out)


def main(argv: list[str] | None = None) -> int:
    p = _cli.subject_parser(__doc__.splitlines()[0], "processed/reference", ("raw", "imu", "orientation"))
    return _cli.run(reference, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
