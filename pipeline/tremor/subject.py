"""A subject's identified tremor: the document of ``processed/tremor/<subject>.json`` (docs/tremor.md).

``subject_tremor(subject, raw_dir, imu_dir, ori_dir, cfg, ref_cfg, anatomy, model, source)`` runs
the paths the subject's sensors allow (``pipeline.tremor.sensors.tremor_paths``):

* the joint path (schema ``tremor/1``, ``joint_document``): the full-rate joint angles
  (``pipeline.tremor.angles``: the reference stage's calibration and decomposition of the fused
  orientations, or ``*.truth.csv``), every recording checked long and fast enough (a DataError
  naming it otherwise), the model's anatomy scaled to the subject's body (``pipeline.tremor.body``)
  and the tremor identified (``pipeline.tremor.identify``; the typed sections ``tremor``,
  ``reference``, ``sim.anatomy``, ``sim.body``, which the stage parses and checks);
* the wrist path (schema ``tremor-wrist/1``, ``distal_document``): ``pipeline.tremor.wrist`` on
  every recording of the ingest table, whatever its task (parameters ``tremor`` and
  ``tremor.wrist``), with a wrist (else hand) sensor;
* both: the joint path's document, with the wrist path's under its ``wrist`` key.

A subject with neither kind of sensor is a DataError naming its subject.yaml.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.body import AnatomyConfig, BodyConfig
from pipeline.errors import DataError
from pipeline.imu.formats import SUBJECT_FILE, SubjectSpec, load_subject
from pipeline.imu.ingest import read_imu_table
from pipeline.imu.reference import ReferenceConfig
from pipeline.tremor.angles import subject_recording_angles
from pipeline.tremor.body import body_matrices
from pipeline.tremor.identify import TooShort, TremorIdentificationConfig, check_recording, identify
from pipeline.tremor.sensors import TremorPaths, sensor_of, tremor_paths, wrist_recordings
from pipeline.tremor.wrist import wrist_document


def joint_document(subject: str, raw_dir: Path, imu_dir: Path, ori_dir: Path, spec: SubjectSpec,
                   cfg: TremorIdentificationConfig, ref_cfg: ReferenceConfig, anatomy: AnatomyConfig,
                   model: BodyConfig, source: str | Path) -> dict[str, Any]:
    """The joint path's document (schema tremor/1) of ``subject`` (module docstring); ``source``:
    the parameter file, named in errors about ``anatomy``."""
    kind, recs = subject_recording_angles(subject, raw_dir, imu_dir, ori_dir, ref_cfg, spec.sample_rate_hz)
    for rec, path in recs:
        try:
            check_recording(len(rec.q_deg), rec.rate_hz, cfg)
        except TooShort as exc:
            raise DataError(path, str(exc)) from None
    body = body_matrices(spec, anatomy, model, source)
    return {"subject": subject, "source": kind, **identify([r for r, _ in recs], body, cfg)}


def distal_document(subject: str, imu_dir: Path, spec: SubjectSpec, segment: str,
                    cfg: TremorIdentificationConfig) -> dict[str, Any]:
    """The wrist path's document (schema tremor-wrist/1) of ``subject``'s ``segment`` sensor, from
    every recording of its ingest table (``imu_dir/<subject>.parquet``)."""
    imu_path = imu_dir / f"{subject}.parquet"
    if not imu_path.exists():
        raise DataError(imu_path, f"not found (run the ingest stage for {subject!r})")
    table, meta = read_imu_table(imu_path)
    files = {spec.recording_name(p): p for p in spec.recordings()}
    recs = wrist_recordings(table, meta, segment, files, imu_path)
    return wrist_document(subject, recs, cfg, sensor_of(meta, segment))


def subject_tremor(subject: str, raw_dir: Path, imu_dir: Path, ori_dir: Path, cfg: TremorIdentificationConfig,
                   ref_cfg: ReferenceConfig, anatomy: AnatomyConfig, model: BodyConfig,
                   source: str | Path = "params.yaml") -> tuple[dict[str, Any], TremorPaths]:
    """(the tremor document, the paths run) of ``subject`` (module docstring); ``raw_dir``:
    ``raw/<subject>``; ``imu_dir``, ``ori_dir``: the ingest and fuse outputs; ``source``: the
    parameter file (named in errors)."""
    spec = load_subject(raw_dir)
    paths = tremor_paths(spec.segments)
    if not paths.joints and paths.distal is None:
        raise DataError(raw_dir / SUBJECT_FILE, f"no sensor the tremor stage can read (segments {', '.join(spec.segments) or 'none'}): "
                                                "it needs upper_arm and forearm sensors (joint angles) or a wrist or hand sensor")
    doc = joint_document(subject, raw_dir, imu_dir, ori_dir, spec, cfg, ref_cfg, anatomy, model, source) if paths.joints else None
    wrist = distal_document(subject, imu_dir, spec, paths.distal, cfg) if paths.distal else None
    if doc is not None and wrist is not None:
        doc["wrist"] = wrist
    return (doc if doc is not None else wrist), paths
