"""Ingest: read a subject's raw recordings, validate them, convert to SI units in the sensor frame
and resample to one uniform rate; the result is the processed IMU table (one row per sample).

Table columns: ``recording`` (file stem), ``movement``, ``take``, ``t`` (s from 0, uniform), then
per segment present ``{segment}_acc_x/y/z`` (m/s², specific force), ``{segment}_gyr_x/y/z``
(rad/s) and, where the sensor has one, ``{segment}_mag_x/y/z`` (µT), all in the sensor frame.
Metadata: subject, sample_rate_hz, sensors {segment: {id, mounting_wxyz}}, body, reference_source.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.signal import butter, sosfiltfilt

from pipeline.errors import DataError
from pipeline.imu import validate
from pipeline.imu.formats import (
    AXES,
    MOVEMENTS,
    TRUTH_COLUMNS,
    SEGMENTS,
    UNIT_TO_SI,
    SubjectSpec,
    load_subject,
    parse_recording_name,
)
from pipeline.imu.validate import ValidationConfig
from pipeline.io import read_parquet_metadata

INDEX_COLUMNS: tuple[str, ...] = ("recording", "movement", "take", "t")


@dataclass
class IngestConfig:
    """The ``ingest`` section of params.yaml (defaults = conf/ingest/default.yaml)."""

    target_rate_hz: float | None = None  # resample every subject to this rate; None keeps its own rate
    antialias: bool = True  # zero-phase low-pass at 0.8 × the new Nyquist before downsampling
    validation: ValidationConfig = field(default_factory=ValidationConfig)


def imu_columns(segment: str, quantity: str) -> list[str]:
    """``['{segment}_{quantity}_x', ..._y, ..._z]`` of the processed table."""
    return [f"{segment}_{quantity}_{a}" for a in AXES]


def to_si(spec: SubjectSpec, raw: pd.DataFrame) -> dict[str, dict[str, np.ndarray]]:
    """Sensor id -> quantity -> [N, 3] values in m/s², rad/s, µT (sensor frame)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for s in spec.sensors:
        out[s.id] = {}
        for quantity in ("acc", "gyr", "mag"):
            unit = getattr(s.units, quantity)
            if unit is not None:
                out[s.id][quantity] = raw[s.columns(quantity)].to_numpy() * UNIT_TO_SI[quantity][unit]
    return out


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


def load_recording(path: Path, spec: SubjectSpec, cfg: IngestConfig) -> tuple[pd.DataFrame, tuple[float, float]]:
    """One validated recording as processed-table rows (SI, uniform rate, t from 0), and the first
    and last raw timestamp (s)."""
    movement, take = parse_recording_name(path.name[: -len(".csv")], path)
    raw = validate.read_csv_checked(path, spec.csv_columns())
    time = raw["time"].to_numpy()
    validate.check_time(path, time, spec.sample_rate_hz, cfg.validation)
    si = to_si(spec, raw)
    validate.check_sensor_physics(path, spec, raw, si, cfg.validation)
    names, blocks = [], []
    for segment in spec.segments:
        sensor = spec.sensor(segment)
        for quantity, values in si[sensor.id].items():
            names += imu_columns(segment, quantity)
            blocks.append(values)
    rate = cfg.target_rate_hz or spec.sample_rate_hz
    t, values = resample(time, np.hstack(blocks), rate, spec.sample_rate_hz, cfg.antialias)
    df = pd.DataFrame(values, columns=names)
    df.insert(0, "t", t)
    df.insert(0, "take", np.int64(take))
    df.insert(0, "movement", movement)
    df.insert(0, "recording", path.name[: -len(".csv")])
    return df, (float(time[0]), float(time[-1]))


def read_truth(path: str | Path) -> pd.DataFrame:
    """A ``<recording>.truth.csv``: ``time`` (s, the recording's clock) then TRUTH_COLUMNS (deg)."""
    path = Path(path)
    df = validate.read_csv_checked(path, ["time", *TRUTH_COLUMNS])
    dt = np.diff(df["time"].to_numpy())
    if len(df) < 2 or (dt <= 0).any():
        row = int(np.flatnonzero(dt <= 0)[0]) + 1 if len(df) >= 2 else 0
        raise DataError(path, f"line {row + 2}, column time: timestamps must increase strictly")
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


def ingest_subject(directory: str | Path, cfg: IngestConfig | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Validate and convert every recording of the subject in ``directory``: (table, metadata)."""
    cfg = cfg or IngestConfig()
    directory = Path(directory)
    if not directory.is_dir():
        raise DataError(directory, "subject directory not found")
    spec = load_subject(directory)
    paths = spec.recordings()
    if not paths:
        raise DataError(directory, "no recordings (<movement>_<take>.csv) found")

    def order(p: Path) -> tuple[int, int]:
        movement, take = parse_recording_name(p.stem, p)
        return MOVEMENTS.index(movement), take

    paths.sort(key=order)
    stems = {p.stem for p in paths}
    for truth in sorted(directory.glob("*.truth.csv")):
        if truth.name[: -len(".truth.csv")] not in stems:
            raise DataError(truth, "truth file without a recording of the same name")
    tables = []
    for path in paths:
        df, raw_time = load_recording(path, spec, cfg)
        truth = path.with_name(path.stem + ".truth.csv")
        if truth.exists():
            _check_truth(truth, raw_time, spec.sample_rate_hz)
        elif spec.reference_source == "truth":
            raise DataError(truth, "missing: subject.yaml says reference_source: truth")
        tables.append(df)
    table = pd.concat(tables, ignore_index=True)
    return table, table_metadata(spec, cfg.target_rate_hz or spec.sample_rate_hz)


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
