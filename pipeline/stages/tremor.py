"""Stage tremor: a subject's recordings -> processed/tremor/<subject>.json (schema: docs/tremor.md).

    python -m pipeline.stages.tremor <subject> [--params params.yaml]

Which path runs follows the subject's sensors (``pipeline.tremor.sensors.tremor_paths``):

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

from pipeline.config import load_params, load_typed, section
from pipeline.errors import ConfigError, DataError
from pipeline.imu.formats import SUBJECT_FILE, SubjectSpec, load_subject
from pipeline.imu.ingest import read_imu_table
from pipeline.imu.reference import ReferenceConfig
from pipeline.io import write_json
from pipeline.stages import _cli
from pipeline.tremor.angles import subject_recording_angles
from pipeline.tremor.body import body_matrices
from pipeline.tremor.identify import TooShort, TremorIdentificationConfig, check_recording, identify
from pipeline.tremor.sensors import sensor_of, tremor_paths, wrist_recordings
from pipeline.tremor.wrist import wrist_document

log = logging.getLogger("pipeline.tremor")


def joint_document(args: argparse.Namespace, spec: SubjectSpec, cfg: TremorIdentificationConfig) -> dict:
    """The joint path's document (schema tremor/1) of ``args.subject``."""
    ref_cfg = load_typed(ReferenceConfig, "reference", args.params)
    ref_cfg.check(args.params)
    raw_dir = args.raw / args.subject
    source, recs = subject_recording_angles(args.subject, raw_dir, args.imu, args.orientation, ref_cfg, spec.sample_rate_hz)
    for rec, path in recs:
        try:
            check_recording(len(rec.q_deg), rec.rate_hz, cfg)
        except TooShort as exc:
            raise DataError(path, str(exc)) from None
    body = body_matrices(spec, section(load_params(args.params), "sim", args.params), args.params)
    return {"subject": args.subject, "source": source, **identify([r for r, _ in recs], body, cfg)}


def distal_document(args: argparse.Namespace, spec: SubjectSpec, segment: str, cfg: TremorIdentificationConfig) -> dict:
    """The wrist path's document (schema tremor-wrist/1) of ``args.subject``'s ``segment`` sensor,
    from every recording of its ingest table."""
    imu_path = args.imu / f"{args.subject}.parquet"
    if not imu_path.exists():
        raise DataError(imu_path, f"not found (run the ingest stage for {args.subject!r})")
    table, meta = read_imu_table(imu_path)
    files = {spec.recording_name(p): p for p in spec.recordings()}
    recs = wrist_recordings(table, meta, segment, files, imu_path)
    return wrist_document(args.subject, recs, cfg, sensor_of(meta, segment))


def tremor(args: argparse.Namespace) -> None:
    cfg = load_typed(TremorIdentificationConfig, "tremor", args.params)
    if problems := cfg.problems():
        raise ConfigError(args.params, "tremor: " + "; ".join(problems))
    raw_dir = args.raw / args.subject
    spec = load_subject(raw_dir)
    paths = tremor_paths(spec.segments)
    if not paths.joints and paths.distal is None:
        raise DataError(raw_dir / SUBJECT_FILE, f"no sensor the tremor stage can read (segments {', '.join(spec.segments) or 'none'}): "
                                                "it needs upper_arm and forearm sensors (joint angles) or a wrist or hand sensor")
    doc = joint_document(args, spec, cfg) if paths.joints else None
    wrist = distal_document(args, spec, paths.distal, cfg) if paths.distal else None
    if doc is not None and wrist is not None:
        doc["wrist"] = wrist
    doc = doc if doc is not None else wrist
    out = args.out / f"{args.subject}.json"
    write_json(doc, out)
    if paths.joints:
        found = ", ".join(f"{a} {doc['joints'][a]['amplitude_deg']:.2f} deg" for a in doc["axes"]) or "none"
        log.info("%s: %d recordings; tremor at %s Hz on %s -> %s", args.subject, len(doc["recordings"]), doc["dominant_hz"], found, out)
    if wrist is not None:
        log.info("%s: %s sensor, %d recordings, %d of %d windows with tremor; %s at %.2f Hz, %.1f deg/s (%.2f deg) -> %s",
                 args.subject, paths.distal, len(wrist["recordings"]), wrist["windows_tremor"], wrist["windows_total"],
                 wrist["status"], wrist["frequency_hz"], wrist["amplitude_deg_s"]["mean"], wrist["amplitude_deg"]["mean"], out)


def main(argv: list[str] | None = None) -> int:
    p = _cli.subject_parser(__doc__.splitlines()[0], "processed/tremor", ("raw", "imu", "orientation"))
    return _cli.run(tremor, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
