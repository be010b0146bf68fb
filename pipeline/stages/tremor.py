"""Stage tremor: a subject's recordings -> processed/tremor/<subject>.json (schema: docs/tremor.md).

    python -m pipeline.stages.tremor <subject> [--params params.yaml]

Which path runs follows the subject's sensors (``pipeline.tremor.sensors.tremor_paths``; the library:
pipeline.tremor.subject):

* upper_arm and forearm sensors: per joint (schema ``tremor/1``), from the full-rate joint angles
  before the reference's low-pass: with reference source ``imu``, the reference stage's
  calibration and decomposition (parameters ``reference``) of the fused orientations; with
  ``truth``, raw/<subject>/*.truth.csv (pipeline.tremor.angles). Then pipeline.tremor.identify
  (parameters ``tremor``) with the subject's body (pipeline.tremor.body: ``sim.anatomy``,
  ``sim.body``);
* a wrist (else hand) sensor and no arm sensors: the wrist path (schema ``tremor-wrist/1``,
  pipeline.tremor.wrist, parameters ``tremor`` and ``tremor.wrist``) on every recording of the
  ingest table, whatever its task;
* both: the joint path's document, with the wrist path's under its ``wrist`` key.

A recording too short or too slowly sampled is an error naming it; a subject with neither kind of
sensor is an error naming its subject.yaml; a joint or a subject without tremor is reported as such.
"""

from __future__ import annotations

import argparse
import logging
import sys

from pipeline.body import AnatomyConfig, BodyConfig
from pipeline.config import load_params, section, typed
from pipeline.errors import ConfigError
from pipeline.imu.reference import ReferenceConfig
from pipeline.io import write_json
from pipeline.stages import _cli
from pipeline.tremor.identify import TremorIdentificationConfig
from pipeline.tremor.subject import subject_tremor

log = logging.getLogger("pipeline.tremor")


def tremor(args: argparse.Namespace) -> None:
    params, src = load_params(args.params), args.params
    cfg = typed(TremorIdentificationConfig, section(params, "tremor", src), src, "tremor")
    if problems := cfg.problems():
        raise ConfigError(src, "tremor: " + "; ".join(problems))
    ref_cfg = typed(ReferenceConfig, section(params, "reference", src), src, "reference")
    ref_cfg.check(src)
    anatomy = typed(AnatomyConfig, section(params, "sim.anatomy", src), src, "sim.anatomy")
    model = typed(BodyConfig, section(params, "sim.body", src), src, "sim.body")
    doc, paths = subject_tremor(args.subject, args.raw / args.subject, args.imu, args.orientation,
                                cfg, ref_cfg, anatomy, model, src)
    out = args.out / f"{args.subject}.json"
    write_json(doc, out)
    if paths.joints:
        found = ", ".join(f"{a} {doc['joints'][a]['amplitude_deg']:.2f} deg" for a in doc["axes"]) or "none"
        log.info("%s: %d recordings; tremor at %s Hz on %s -> %s", args.subject, len(doc["recordings"]), doc["dominant_hz"], found, out)
    if paths.distal:
        wrist = doc["wrist"] if paths.joints else doc
        log.info("%s: %s sensor, %d recordings, %d of %d windows with tremor; %s at %.2f Hz, %.1f deg/s (%.2f deg) -> %s",
                 args.subject, paths.distal, len(wrist["recordings"]), wrist["windows_tremor"], wrist["windows_total"],
                 wrist["status"], wrist["frequency_hz"], wrist["amplitude_deg_s"]["mean"], wrist["amplitude_deg"]["mean"], out)


def main(argv: list[str] | None = None) -> int:
    p = _cli.subject_parser(__doc__.splitlines()[0], "processed/tremor", ("raw", "imu", "orientation"))
    return _cli.run(tremor, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
