"""Stage tremor: a subject's recordings -> processed/tremor/<subject>.json (schema: docs/tremor.md).

    python -m pipeline.stages.tremor <subject> [--params params.yaml]

Full-rate joint angles per recording, before the reference's low-pass: with reference source
``imu``, the reference stage's calibration and decomposition (parameters ``reference``) of the fused
orientations; with ``truth``, raw/<subject>/*.truth.csv (pipeline.tremor.angles). Then
pipeline.tremor.identify (parameters ``tremor``) with the subject's body (pipeline.tremor.body:
``sim.anatomy``, ``sim.body``). A recording too short or too slowly sampled is an error naming it;
a joint without tremor is reported as such.
"""

from __future__ import annotations

import argparse
import logging
import sys

from pipeline.config import load_params, load_typed, section
from pipeline.errors import ConfigError, DataError
from pipeline.imu.formats import load_subject
from pipeline.imu.reference import ReferenceConfig
from pipeline.io import write_json
from pipeline.stages import _cli
from pipeline.tremor.angles import subject_recording_angles
from pipeline.tremor.body import body_matrices
from pipeline.tremor.identify import TooShort, TremorIdentificationConfig, check_recording, identify

log = logging.getLogger("pipeline.tremor")


def tremor(args: argparse.Namespace) -> None:
    cfg = load_typed(TremorIdentificationConfig, "tremor", args.params)
    if problems := cfg.problems():
        raise ConfigError(args.params, "tremor: " + "; ".join(problems))
    ref_cfg = load_typed(ReferenceConfig, "reference", args.params)
    ref_cfg.check(args.params)
    raw_dir = args.raw / args.subject
    spec = load_subject(raw_dir)
    source, recs = subject_recording_angles(args.subject, raw_dir, args.imu, args.orientation, ref_cfg, spec.sample_rate_hz)
    for rec, path in recs:
        try:
            check_recording(len(rec.q_deg), rec.rate_hz, cfg)
        except TooShort as exc:
            raise DataError(path, str(exc)) from None
    body = body_matrices(spec, section(load_params(args.params), "sim", args.params), args.params)
    doc = {"subject": args.subject, "source": source, **identify([r for r, _ in recs], body, cfg)}
    out = args.out / f"{args.subject}.json"
    write_json(doc, out)
    found = ", ".join(f"{a} {doc['joints'][a]['amplitude_deg']:.2f} deg" for a in doc["axes"]) or "none"
    log.info("%s: %d recordings; tremor at %s Hz on %s -> %s", args.subject, len(recs), doc["dominant_hz"], found, out)


def main(argv: list[str] | None = None) -> int:
    p = _cli.subject_parser(__doc__.splitlines()[0], "processed/tremor", ("raw", "imu", "orientation"))
    return _cli.run(tremor, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
