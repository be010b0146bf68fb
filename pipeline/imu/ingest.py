"""Ingest: read a subject's raw recordings, validate them, convert to SI units in the sensor frame
and resample to one uniform rate; the result is the processed IMU table (one row per sample).

Table columns: ``recording`` (the file's recording name), ``movement`` (its task: one of the four
movements or a free-form task such as ``rest``, formats.parse_recording_name), ``take`` (int >= 1),
``t`` (s from 0, uniform), then per segment present ``{segment}_acc_x/y/z`` (m/s², specific
force), ``{segment}_gyr_x/y/z`` (rad/s) and, where the sensor has one, ``{segment}_mag_x/y/z``
(µT), all in the sensor frame. Rows: the four movements first (in MOVEMENTS order), then the
other tasks by name, each by take. Metadata: subject, sample_rate_hz (the table's), sensors
{segment: {id, mounting_wxyz}}, body, reference_source, recording_rates_hz (each file's own rate).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import butter, sosfiltfilt

from pipeline.errors import DataError
from pipeline.imu import readers, validate
from pipeline.imu.formats import (
    AXES,
    MOVEMENTS,
    SEGMENTS,
    TRUTH_COLUMNS,
    TRUTH_SUFFIX,
    UNIT_TO_SI,
    ImportDescription,
    SubjectSpec,
    is_movement,
    load_subject,
    parse_recording_name,
)
from pipeline.imu.readers import RawRecording
from pipeline.imu.validate import ValidationConfig
from pipeline.io import read_parquet_metadata

INDEX_COLUMNS: tuple[str, ...] = ("recording", "movement", "take", "t")
#: ``*.truth.csv``: our CSV layout (comma, one header line of exactly its columns).
TRUTH_LAYOUT = ImportDescription(exact_header=True)


@dataclass
class IngestConfig:
    """The ``ingest`` section of params.yaml (values: conf/ingest/default.yaml)."""

    target_rate_hz: float | None  # resample every subject to this rate, Hz; None keeps its own rate
    antialias: bool  # zero-phase low-pass at 0.8 × the new Nyquist before downsampling
    validation: ValidationConfig


def imu_columns(segment: str, quantity: str) -> list[str]:
    """``['{segment}_{quantity}_x', ..._y, ..._z]`` of the processed table."""
    return [f"{segment}_{quantity}_{a}" for a in AXES]


def to_si(raw: RawRecording) -> dict[str, dict[str, np.ndarray]]:
    """Sensor id -> quantity -> [N, 3] values in m/s², rad/s, µT (sensor frame)."""
    return {
        sid: {q: v * UNIT_TO_SI[q][getattr(raw.units[sid], q)] for q, v in quantities.items()}
        for sid, quantities in raw.values.items()
    }


def resample(time: np.ndarray, values: np.ndarray, rate_hz: float, source_rate_hz: float, antialias: bool) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of ``values`` [N, C] onto t = 0, 1/rate, ... (time shifted to start at 0)."""
    t_rel = time - time[0]
    n = int(np.floor(t_rel[-1] * rate_hz + 1e-6)) + 1
    grid = np.arange(n) / rate_hz
    if antialias and rate_hz < source_rate_hz * (1 - 1e-6):
        sos = butter(4, 0.8 * rate_hz / 2, fs=source_rate_hz, output="sos")
        values = sosfiltfilt(sos, values, axis=0)
    out = np.column_stack([np.interp(grid, t_rel, values[:, j]) for j in range(values.shape[1])])
    return grid, out


@dataclass
class CheckedRecording:
    """One validated recording: its name, task and take, sample times (s, the file's clock or
    i / rate), its rate (Hz) and the SI values (sensor id -> quantity -> [N, 3])."""

    path: Path
    name: str
    task: str
    take: int
    time: np.ndarray
    rate_hz: float
    si: dict[str, dict[str, np.ndarray]]


def read_checked(path: Path, spec: SubjectSpec, cfg: IngestConfig) -> CheckedRecording:
    """Read one recording file and run every check of pipeline.imu.validate on it."""
    name = spec.recording_name(path)
    task, take = parse_recording_name(name, path)
    raw = readers.read_recording(path, spec)
    if raw.time_s is None:
        assert raw.rate_hz is not None  # formats: a file without a clock has a declared rate
        validate.check_samples(path, raw.n, cfg.validation)
        rate, time = raw.rate_hz, np.arange(raw.n) / raw.rate_hz
    else:
        rate = validate.check_time(path, raw.time_s, raw.rate_hz, cfg.validation, raw.where, raw.time_label, raw.rate_from)
        time = raw.time_s
    si = to_si(raw)
    validate.check_sensor_physics(path, spec, raw, si, rate, cfg.validation)
    return CheckedRecording(path, name, task, take, time, rate, si)


def recording_rows(rec: CheckedRecording, spec: SubjectSpec, rate_hz: float, antialias: bool) -> pd.DataFrame:
    """A checked recording as processed-table rows at ``rate_hz`` (t from 0)."""
    names, blocks = [], []
    for segment in spec.segments:
        sensor = spec.sensor(segment)
        for quantity, values in rec.si[sensor.id].items():
            names += imu_columns(segment, quantity)
            blocks.append(values)
    t, values = resample(rec.time, np.hstack(blocks), rate_hz, rec.rate_hz, antialias)
    df = pd.DataFrame(values, columns=names)
    df.insert(0, "t", t)
    df.insert(0, "take", np.int64(rec.take))
    df.insert(0, "movement", rec.task)
    df.insert(0, "recording", rec.name)
    return df


def load_recording(path: Path, spec: SubjectSpec, cfg: IngestConfig) -> tuple[pd.DataFrame, tuple[float, float]]:
    """One validated recording as processed-table rows (SI, uniform rate, t from 0) at
    ``cfg.target_rate_hz`` or its own rate, and its first and last sample time (s)."""
    rec = read_checked(path, spec, cfg)
    return recording_rows(rec, spec, cfg.target_rate_hz or rec.rate_hz, cfg.antialias), (float(rec.time[0]), float(rec.time[-1]))


def read_truth(path: str | Path) -> pd.DataFrame:
    """A ``<recording>.truth.csv``: ``time`` (s, the recording's clock) then TRUTH_COLUMNS (deg);
    DataError naming the file and line for a bad header, line or number, or time not increasing."""
    path = Path(path)
    columns = ["time", *TRUTH_COLUMNS]
    values, _, _, first = readers.read_table(path, TRUTH_LAYOUT, columns, exact=columns)
    df = pd.DataFrame(values, columns=columns)
    dt = np.diff(df["time"].to_numpy())
    if len(df) < 2 or (dt <= 0).any():
        row = int(np.flatnonzero(dt <= 0)[0]) + 1 if len(df) >= 2 else 0
        raise DataError(path, f"line {first + row}, column time: timestamps must increase strictly")
    return df


def _check_truth(path: Path, raw_time: tuple[float, float], rate_hz: float) -> None:
    truth = read_truth(path)
    t0, t1 = raw_time
    tol = 1.5 / rate_hz
    if abs(truth["time"].iloc[0] - t0) > tol or abs(truth["time"].iloc[-1] - t1) > tol:
        raise DataError(
            path,
            f"column time: spans {truth['time'].iloc[0]:g}..{truth['time'].iloc[-1]:g} s but its recording "
            f"spans {t0:g}..{t1:g} s (same clock expected)",
        )


def recording_order(task: str, take: int) -> tuple[int, str, int]:
    """Sort key of a recording: the four movements first (MOVEMENTS order), then tasks by name."""
    return (MOVEMENTS.index(task) if is_movement(task) else len(MOVEMENTS), task, take)


def output_rate(spec: SubjectSpec, rates: list[float], cfg: IngestConfig) -> float:
    """The table's rate: ``ingest.target_rate_hz``, else the subject's declared rate, else the
    lowest of its recordings' rates (no recording is upsampled)."""
    return float(cfg.target_rate_hz or spec.sample_rate_hz or min(rates))


def ingest_subject(directory: str | Path, cfg: IngestConfig) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Validate and convert every recording of the subject in ``directory``: (table, metadata)."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DataError(directory, "subject directory not found")
    spec = load_subject(directory)
    paths = spec.recordings()
    if not paths:
        raise DataError(directory, f"no recordings (<task>_<take>{spec.layout.suffix} or <task>{spec.layout.suffix}) found")  # type: ignore[union-attr]
    labels = {p: parse_recording_name(spec.recording_name(p), p) for p in paths}
    seen: dict[tuple[str, int], Path] = {}
    for p, key in labels.items():
        if key in seen:
            raise DataError(p, f"the same recording as {seen[key].name} (task {key[0]}, take {key[1]}): keep one")
        seen[key] = p
    paths.sort(key=lambda p: recording_order(*labels[p]))
    names = {spec.recording_name(p) for p in paths}
    for truth in sorted(directory.glob("*" + TRUTH_SUFFIX)):
        if truth.name[: -len(TRUTH_SUFFIX)] not in names:
            raise DataError(truth, "truth file without a recording of the same name")
    recs = []
    for path in paths:
        rec = read_checked(path, spec, cfg)
        truth = path.with_name(rec.name + TRUTH_SUFFIX)
        if truth.exists():
            _check_truth(truth, (float(rec.time[0]), float(rec.time[-1])), rec.rate_hz)
        elif spec.reference_source == "truth":
            raise DataError(truth, "missing: subject.yaml says reference_source: truth")
        recs.append(rec)
    rate = output_rate(spec, [r.rate_hz for r in recs], cfg)
    table = pd.concat([recording_rows(r, spec, rate, cfg.antialias) for r in recs], ignore_index=True)
    meta = table_metadata(spec, rate)
    meta["recording_rates_hz"] = {r.name: float(r.rate_hz) for r in recs}
    return table, meta


def table_metadata(spec: SubjectSpec, rate_hz: float) -> dict[str, Any]:
    return {
        "subject": spec.name,
        "sample_rate_hz": float(rate_hz),
        "sensors": {
            seg: {
                "id": spec.sensor(seg).id,
                "mounting_wxyz": None if spec.sensor(seg).mounting_wxyz is None else list(spec.sensor(seg).mounting_wxyz),
            }
            for seg in spec.segments
        },
        "body": dataclasses.asdict(spec.body),
        "reference_source": spec.reference_source,
    }


def read_imu_table(path: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A processed IMU table and its metadata (see the module docstring)."""
    return pd.read_parquet(path), read_parquet_metadata(path)


def segments_in(table: pd.DataFrame) -> list[str]:
    """Segments with columns in a processed table, e.g. ['torso', 'upper_arm', 'forearm']."""
    return [s for s in SEGMENTS if f"{s}_acc_x" in table.columns]
