"""What the tremor identification reads: a subject's full-rate joint angles, before the reference's low-pass.

``subject_recording_angles(subject, raw_dir, imu_dir, ori_dir, cfg)`` gives, per recording,
``RecordingAngles`` (deg, ``pipeline.arm.MEASURED_JOINTS``, at the recording's rate) and the raw
file it came from (for error messages). The source is the reference stage's
(``pipeline.imu.reference.reference_source``): ``imu`` calibrates and decomposes the fused
orientations exactly as the reference does (``pipeline.imu.reference.subject_angles``), ``truth``
reads ``raw/<subject>/*.truth.csv``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.imu.reference import ReferenceConfig, read_table, reference_source, subject_angles, truth_recordings
from pipeline.tremor.identify import RecordingAngles


def angles_from_imu(subject: str, raw_dir: Path, imu_dir: Path, ori_dir: Path,
                    cfg: ReferenceConfig) -> list[tuple[RecordingAngles, Path]]:
    """Full-rate joint angles of every recording from the ingest and fuse outputs
    (``<imu_dir>/<subject>.parquet``, ``<ori_dir>/<subject>.parquet``)."""
    imu_path, ori_path = imu_dir / f"{subject}.parquet", ori_dir / f"{subject}.parquet"
    imu, imu_meta = read_table(imu_path)
    ori, ori_meta = read_table(ori_path)
    a = subject_angles(imu, imu_meta, ori, ori_meta, raw_dir / "subject.yaml", cfg, imu_path, ori_path)
    return [(RecordingAngles(r.name, r.movement, r.take, a.rate_hz, np.rad2deg(q)), raw_dir / f"{r.name}.csv")
            for r, q in zip(a.recordings, a.angles_rad)]


def angles_from_truth(raw_dir: Path, rate_hz: float) -> list[tuple[RecordingAngles, Path]]:
    """Full-rate joint angles of every ``*.truth.csv`` (at its own rate; ``rate_hz``, the subject's,
    where a file's times cannot tell)."""
    out = []
    for name, movement, take, t, q, f in truth_recordings(raw_dir):
        rate = (len(t) - 1) / t[-1] if t[-1] > 0 else rate_hz
        out.append((RecordingAngles(name, movement, take, float(rate), q), f))
    return out


def subject_recording_angles(subject: str, raw_dir: Path, imu_dir: Path, ori_dir: Path, cfg: ReferenceConfig,
                             rate_hz: float) -> tuple[str, list[tuple[RecordingAngles, Path]]]:
    """(source, per-recording angles and raw file) of ``subject`` (module docstring); ``rate_hz``:
    subject.yaml's sample rate."""
    source = reference_source(cfg, raw_dir / "subject.yaml")
    if source == "truth":
        return source, angles_from_truth(raw_dir, rate_hz)
    return source, angles_from_imu(subject, raw_dir, imu_dir, ori_dir, cfg)
