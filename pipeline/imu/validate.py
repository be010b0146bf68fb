"""Checks of one raw recording; each failure is a DataError naming the file, the line or column and
the problem.

Structure (header, field counts, numbers, NaN/Inf) is checked where a file is read
(pipeline.imu.readers). Time: strictly increasing, no gap longer than ``max_gap_s``, the declared rate.
Physics (after conversion to SI): saturation (values at the declared full-scale range, or a
flat-topped run at a column's extreme), gravity magnitude at rest, and gyro units:
  * magnitude: a human arm does not turn faster than ``max_rate_rad_s`` (2000 °/s);
  * consistency: while the sensor turns about a horizontal axis, the gravity direction seen by the
    accelerometer turns with it. The path that direction travels (low-passed, degrees) and the
    path the gyro's rate perpendicular to it integrates to agree within a factor ~2 for correct
    units (linear acceleration and noise make up the rest; measured 0.44-1.28 on the virtual and
    the Endrei recordings); a deg/rad mix-up makes them differ by 57. The decision threshold is
    the geometric middle, √57.3 ≈ 7.6.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import butter, sosfiltfilt

from pipeline.errors import DataError
from pipeline.imu.formats import STANDARD_GRAVITY, UNIT_TO_SI, SensorSpec, SubjectSpec, Units
from pipeline.imu.readers import RawRecording

DEG = np.pi / 180.0


@dataclass
class SaturationConfig:
    """``ingest.validation.saturation``: when a column is clipped at a rail (values in SI units)."""

    min_run: int  # consecutive identical samples at a column's max or min: flat-topped at a rail
    range_fraction: float  # |value| >= fraction · declared range (acc_range/gyr_range): saturated
    # Rails are full-scale ranges, never below these (±2 g, ±125 °/s are the smallest in use); a
    # quantised smooth peak below them that repeats a value is not a rail.
    min_acc_rail_m_s2: float  # m/s²
    min_gyr_rail_rad_s: float  # rad/s


@dataclass
class RestConfig:
    """``ingest.validation.rest``: gravity's magnitude at rest."""

    gyro_threshold_rad_s: float  # samples turning slower than this count as rest, rad/s
    min_rest_s: float  # with less rest than this, the whole recording's median |a| is used, s
    acc_tolerance_m_s2: float  # allowed |median |a| at rest − 9.81|, m/s²


@dataclass
class GyroUnitsConfig:
    """``ingest.validation.gyro_units``: the gyro's declared unit (module docstring)."""

    max_rate_rad_s: float  # 99.9th percentile of |ω| above this: not a human arm (2000 °/s), rad/s
    lowpass_hz: float  # low-pass of acc and gyro before comparing their rotation paths, Hz
    min_path_deg: float  # less rotation than this (either path): too little to tell, deg
    ratio_limit: float  # gyro path / gravity path beyond this (or below 1/this): wrong unit; √57.3


@dataclass
class ValidationConfig:
    """``ingest.validation``: the checks of one raw recording."""

    max_gap_s: float  # longest allowed interval between two samples, s
    rate_tolerance: float  # relative difference of measured (median) and declared rate
    min_samples: int  # shortest accepted recording, samples
    saturation: SaturationConfig
    rest: RestConfig
    gyro_units: GyroUnitsConfig


# --- time --------------------------------------------------------------------------------------


def _csv_line(row: int) -> str:
    """``line <n>`` of data row ``row`` (from 0) of a CSV whose line 1 is the header."""
    return f"line {row + 2}"


def check_time(
    path: Path, time: np.ndarray, declared_rate_hz: float | None, cfg: ValidationConfig,
    where: Callable[[int], str] = _csv_line, column: str = "column time",
    declared_as: str = "sample_rate_hz in subject.yaml",
) -> float:
    """Strictly increasing, no gap > max_gap_s and, where a rate is declared, a median rate within
    tolerance of it. Returns the recording's rate (Hz): the declared one, else the measured one.
    ``where(row)`` names a sample's place in the file, ``column`` the time column, ``declared_as``
    what declared the rate (for messages)."""
    if len(time) < cfg.min_samples:
        raise DataError(path, f"only {len(time)} samples (at least {cfg.min_samples} needed)")
    dt = np.diff(time)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0]) + 1
        kind = "duplicate" if dt[i - 1] == 0 else "non-monotonic (decreasing)"
        raise DataError(path, f"{where(i)}, {column}: {kind} timestamp {time[i]:g} s after {time[i - 1]:g} s")
    gaps = np.flatnonzero(dt > cfg.max_gap_s)
    if gaps.size:
        i = int(gaps[0]) + 1
        raise DataError(
            path,
            f"{where(i)}, {column}: gap of {dt[i - 1]:.3f} s before {time[i]:g} s "
            f"(limit ingest.validation.max_gap_s = {cfg.max_gap_s} s); {gaps.size} gap(s) in all",
        )
    measured = 1.0 / float(np.median(dt))
    if declared_rate_hz is None:
        return float(f"{measured:.6g}")  # timestamps tell the rate to a few ppm at best
    if abs(measured / declared_rate_hz - 1.0) > cfg.rate_tolerance:
        raise DataError(path, f"{column}: measured sample rate {measured:.2f} Hz differs from {declared_as}")
    return float(declared_rate_hz)


def check_samples(path: Path, n: int, cfg: ValidationConfig) -> None:
    """A recording without a clock still needs ``min_samples`` samples."""
    if n < cfg.min_samples:
        raise DataError(path, f"only {n} samples (at least {cfg.min_samples} needed)")


# --- physics -----------------------------------------------------------------------------------


def _longest_run(mask: np.ndarray) -> tuple[int, int]:
    """(length, start) of the longest run of True in ``mask``."""
    if not mask.any():
        return 0, 0
    padded = np.concatenate([[0], mask.astype(np.int8), [0]])
    edges = np.flatnonzero(np.diff(padded))
    starts, ends = edges[0::2], edges[1::2]
    k = int(np.argmax(ends - starts))
    return int(ends[k] - starts[k]), int(starts[k])


def check_saturation(
    path: Path, sensor: SensorSpec, values: dict[str, np.ndarray], units: Units,
    labels: dict[str, tuple[str, str, str]], cfg: SaturationConfig, where: Callable[[int], str] = _csv_line,
) -> None:
    """Values (``values``: quantity -> [N, 3] in ``units``, the file's) at the declared full-scale
    range, or flat-topped at a column's extreme where that extreme could be a rail (|value| at least
    the smallest full scale in use). The magnetometer is not checked (slow, coarsely quantised
    fields repeat their extremes). ``labels``: the x, y, z columns' names for messages."""
    for quantity, full_scale, min_rail_si in (
        ("acc", sensor.acc_range, cfg.min_acc_rail_m_s2),
        ("gyr", sensor.gyr_range, cfg.min_gyr_rail_rad_s),
    ):
        to_si = UNIT_TO_SI[quantity][getattr(units, quantity)]
        for j, col in enumerate(labels[quantity]):
            v = values[quantity][:, j]
            if full_scale is not None:
                at_rail = np.flatnonzero(np.abs(v) >= cfg.range_fraction * full_scale)
                if at_rail.size:
                    i = int(at_rail[0])
                    raise DataError(
                        path,
                        f"{where(i)}, column {col}: saturated, {v[i]:g} at the declared range "
                        f"±{full_scale:g} ({at_rail.size} sample(s))",
                    )
            if np.ptp(v) == 0:
                continue
            for extreme in (v.max(), v.min()):
                if abs(extreme) * to_si < min_rail_si:
                    continue
                run, start = _longest_run(v == extreme)
                if run >= cfg.min_run:
                    raise DataError(
                        path,
                        f"{where(start)}, column {col}: saturated, flat-topped at {extreme:g} for "
                        f"{run} consecutive samples (limit ingest.validation.saturation.min_run = {cfg.min_run})",
                    )


def check_rest_gravity(
    path: Path, sensor: SensorSpec, acc: np.ndarray, gyr: np.ndarray, rate_hz: float, cfg: RestConfig,
    columns: str | None = None, unit: str | None = None,
) -> None:
    """The specific force while the sensor is still must have the magnitude of gravity (SI input).
    ``columns``/``unit``: how messages name the acc columns and their unit (default: our layout's)."""
    norm = np.linalg.norm(acc, axis=1)
    rest = np.linalg.norm(gyr, axis=1) < cfg.gyro_threshold_rad_s
    use_rest = rest.sum() >= cfg.min_rest_s * rate_hz
    level = float(np.median(norm[rest] if use_rest else norm))
    if abs(level - STANDARD_GRAVITY) <= cfg.acc_tolerance_m_s2:
        return
    ratio = level / STANDARD_GRAVITY
    hint = ""
    if abs(ratio * STANDARD_GRAVITY - 1.0) < 0.2:
        hint = " (values look like g: declare units.acc: g)"
    elif abs(ratio / STANDARD_GRAVITY - 1.0) < 0.2:
        hint = " (values look like m/s^2: declare units.acc: m/s^2)"
    where = "at rest" if use_rest else "over the recording (no rest found)"
    raise DataError(
        path,
        f"columns {columns or sensor.id + '_acc_*'}: acceleration magnitude {where} is {level:.3g} m/s² after converting from "
        f"'{unit or sensor.units.acc}', far from 9.81 (tolerance {cfg.acc_tolerance_m_s2} m/s²): wrong units?{hint}",
    )


def rotation_paths_deg(acc: np.ndarray, gyr: np.ndarray, rate_hz: float, lowpass_hz: float) -> tuple[float, float]:
    """(path of the gravity direction, path the gyro says it took), both in degrees.

    The first sums the angles between successive directions of the low-passed specific force
    (every 0.05 s); the second integrates |ω⊥|, the gyro's rate about axes perpendicular to that
    direction (only those turn it). The gyro's median is removed first (bias)."""
    sos = butter(2, min(lowpass_hz, 0.45 * rate_hz), fs=rate_hz, output="sos")
    f = sosfiltfilt(sos, acc, axis=0)
    w = sosfiltfilt(sos, gyr - np.median(gyr, axis=0), axis=0)
    f_hat = f / np.linalg.norm(f, axis=1, keepdims=True)
    coarse = f_hat[:: max(1, int(round(0.05 * rate_hz)))]
    tilt = np.sum(np.arccos(np.clip(np.sum(coarse[1:] * coarse[:-1], axis=1), -1.0, 1.0)))
    w_perp = w - np.sum(w * f_hat, axis=1, keepdims=True) * f_hat
    turned = np.sum(np.linalg.norm(w_perp, axis=1)) / rate_hz
    return float(np.rad2deg(tilt)), float(np.rad2deg(turned))


def check_gyro_units(
    path: Path, sensor: SensorSpec, acc: np.ndarray, gyr: np.ndarray, rate_hz: float, cfg: GyroUnitsConfig,
    columns: str | None = None, unit: str | None = None,
) -> None:
    """Gyro values (converted to rad/s from the declared unit) must be plausible for an arm and turn
    as far as the gravity seen by the accelerometer turns (a wrong deg/rad unit is a factor 57).
    ``columns``/``unit``: how messages name the gyro columns and their unit (default: our layout's)."""
    cols = f"columns {columns or sensor.id + '_gyr_*'}"
    declared = unit or sensor.units.gyr
    peak = float(np.percentile(np.linalg.norm(gyr, axis=1), 99.9))
    if peak > cfg.max_rate_rad_s:
        raise DataError(
            path,
            f"{cols}: angular rate {peak:.1f} rad/s (declared '{declared}') exceeds the plausible "
            f"{cfg.max_rate_rad_s} rad/s: are the values deg/s declared as rad/s?",
        )
    if len(acc) < 4 * rate_hz * 0.05 + 16:
        return
    tilt, turned = rotation_paths_deg(acc, gyr, rate_hz, cfg.lowpass_hz)
    if max(tilt, turned) < cfg.min_path_deg:
        return  # too little rotation to tell
    ratio = turned / max(tilt, 1e-9)
    detail = f"gravity direction turned {tilt:.0f}° while the gyro (declared '{declared}') turned {turned:.0f}°"
    if ratio > cfg.ratio_limit:
        raise DataError(path, f"{cols}: {detail}, {ratio:.0f}x too far: are the values deg/s declared as rad/s?")
    if ratio < 1.0 / cfg.ratio_limit:
        raise DataError(path, f"{cols}: {detail}, {1 / ratio:.0f}x too little: are the values rad/s declared as deg/s?")


def check_sensor_physics(
    path: Path, spec: SubjectSpec, raw: RawRecording, si: dict[str, dict[str, np.ndarray]], rate_hz: float,
    cfg: ValidationConfig,
) -> None:
    """All physical checks of every sensor of one recording (``si``: sensor id -> quantity -> [N, 3]
    in SI; ``rate_hz``: the recording's rate)."""
    for sensor in spec.sensors:
        acc, gyr = si[sensor.id]["acc"], si[sensor.id]["gyr"]
        units, groups = raw.units[sensor.id], raw.groups[sensor.id]
        check_gyro_units(path, sensor, acc, gyr, rate_hz, cfg.gyro_units, groups["gyr"], units.gyr)
        check_saturation(path, sensor, raw.values[sensor.id], units, raw.labels[sensor.id], cfg.saturation, raw.where)
        check_rest_gravity(path, sensor, acc, gyr, rate_hz, cfg.rest, groups["acc"], units.acc)
