"""Stage tremor: a subject's recordings -> processed/tremor/<subject>.json (schema: docs/tremor.md).

    python -m pipeline.stages.tremor <subject> [--params params.yaml]

Full-rate joint angles per recording, before the reference's low-pass: with reference source
``imu``, the reference stage's calibration and decomposition (parameters ``reference``) of the fused
orientations; with ``truth``, raw/<subject>/*.truth.csv (pipeline.tremor.angles). Then
pipeline.tremor.identify (parameters ``tremor``) with the subject's body (pipeline.tremor.body:
``sim.anatomy``, ``sim.body``). A recording too short or too slowly sampled is an error naming it;
a joint without tremor is reported as such (pipeline.tremor.subject).
"""

from __future__ import annotations

import argparse
import logging
import sys

from pipeline.config import load_params
from pipeline.io import write_json
from pipeline.stages import _cli
from pipeline.tremor.subject import subject_tremor

log = logging.getLogger("pipeline.tremor")


def tremor(args: argparse.Namespace) -> None:
    doc, n_recordings = subject_tremor(args.subject, args.raw / args.subject, args.imu, args.orientation,
                                       load_params(args.params), args.params)
    out = args.out / f"{args.subject}.json"
    write_json(doc, out)
    found = ", ".join(f"{a} {doc['joints'][a]['amplitude_deg']:.2f} deg" for a in doc["axes"]) or "none"
    log.info("%s: %d recordings; tremor at %s Hz on %s -> %s", args.subject, n_recordings, doc["dominant_hz"], found, out)


def main(argv: list[str] | None = None) -> int:
    p = _cli.subject_parser(__doc__.splitlines()[0], "processed/tremor", ("raw", "imu", "orientation"))
    return _cli.run(tremor, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
