"""Reference joint angles of one subject from its fused sensor orientations.

Method (building blocks in pipeline.imu.calibration), chosen by ``heading``:

* ``magnetometer`` (the filters used the field, and there is a torso sensor): the filters share
  north. Torso mounting: nominal, tilt from gravity (torso upright at rest), forward from the plane
  of shoulder flexion. Each arm mounting then follows in full from the static windows,
  R_GS = (R_ET · R_TG_pose)⁻¹ · R_{E S}, averaged over all recordings (a pose taken slightly
  differently from take to take averages out, and each take's own start pose is then measured).
  A heading difference between the start and end windows is taken out as a linear drift centred
  between them (the filter's heading error has no preferred end).
* ``static_pose`` (no magnetometer, or no torso sensor): every mounting is tilt from gravity; the
  upper arm's forward comes from the plane of shoulder flexion, the forearm's from the elbow (zero
  carrying angle); each sensor's heading is found per recording from the static windows, taking
  the calibration pose as held there (deviations from it go into the reference as offsets).

Only the recordings of the four movements (formats.MOVEMENTS) are calibrated and decomposed: they
start and end at rest in the calibration pose; other tasks need not. A subject without upper_arm
and forearm sensors, or without movement recordings, has an empty reference (``empty_reference``:
no rows, ``empty_reason`` in its metadata).

Without a torso sensor the torso is taken as upright and still, facing the forward of the
calibration (R_ET = I in the shared earth frame). Joint angles: pipeline.arm's decomposition of
R_TU = R_ET⁻¹·R_EU and R_UF = R_EU⁻¹·R_EF (pipeline.imu.joint_angles picks the continuous branch),
then a zero-phase low-pass and linear interpolation onto the simulation's steps.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from pipeline.arm import MEASURED_JOINTS, elbow_angles
from pipeline.errors import ConfigError, DataError
from pipeline.imu.calibration import (
    FORWARD_AXES,
    CalibrationConfig,
    SensorCalibration,
    align_tilt,
    axial_angle,
    heading,
    heading_track,
    pose_rotations,
    static_window,
)
from pipeline.imu.formats import MOVEMENTS, SEGMENTS, is_movement, load_subject, parse_recording_name, read_text
from pipeline.imu.ingest import read_truth
from pipeline.imu.joint_angles import arm_angles, segment_in_earth
from pipeline.imu.resample import resample
from pipeline.io import read_parquet_metadata

log = logging.getLogger(__name__)

#: The segments the joint angles come from; a subject needs upper_arm and forearm (torso optional).
ARM_SEGMENTS = ("torso", "upper_arm", "forearm")
HEADING_MODES = ("auto", "magnetometer", "static_pose")


@dataclasses.dataclass
class SensorStream:
    """One sensor over one recording: filter orientation (sensor -> its earth frame) and
    bias-corrected angular rate (rad/s, sensor frame)."""

    r_es: Rotation
    gyr: np.ndarray

    def up(self, window: slice) -> np.ndarray:
        """Mean earth up in the sensor frame over ``window`` (the filter's, so that a constant
        inclination error of the filter is absorbed by the mounting)."""
        u = self.r_es[window].inv().apply([0.0, 0.0, 1.0]).mean(axis=0)
        return u / np.linalg.norm(u)


@dataclasses.dataclass
class Recording:
    """One recording of a subject: labels, times (s from 0), rate, streams and calibration pose."""

    name: str
    movement: str
    take: int
    t: np.ndarray
    rate_hz: float
    sensors: dict[str, SensorStream]
    pose: dict[str, Rotation]  # R_TG per segment in the pose of the static windows

    def still(self, threshold: float) -> np.ndarray:
        """[N] bool: every sensor's |gyro| below threshold (rad/s)."""
        return np.all([np.linalg.norm(s.gyr, axis=1) < threshold for s in self.sensors.values()], axis=0)


@dataclasses.dataclass
class SubjectCalibration:
    """Mountings of all sensors, the heading mode used, and per-recording diagnostics."""

    sensors: dict[str, SensorCalibration]
    heading: str
    windows_s: dict[str, tuple[float, float]]  # recording -> (start window, end window) length, s

    def as_dict(self) -> dict:
        return {
            "heading": self.heading,
            "sensors": {seg: c.as_dict() for seg, c in self.sensors.items()},
            "static_windows_s": {k: [round(a, 3), round(b, 3)] for k, (a, b) in self.windows_s.items()},
        }


def _windows(rec: Recording, cfg: CalibrationConfig) -> tuple[slice, slice | None]:
    """Start window (at least one sample) and end window (None if shorter than static_min_s)."""
    still = rec.still(cfg.static_gyro_rad_s)
    start = static_window(still, rec.rate_hz, cfg.static_max_s)
    if start.stop - start.start < 1:
        start = slice(0, 1)
    end = static_window(still, rec.rate_hz, cfg.static_max_s, from_end=True)
    min_n = cfg.static_min_s * rec.rate_hz
    if end.stop - end.start < max(1, min_n) or end.start <= start.stop:
        end = None
    return start, end


def _mean_rotation(rs: list[Rotation], names: list[str], outlier_deg: float, what: str) -> Rotation:
    """Mean of per-take mountings, leaving out takes more than outlier_deg from the others' mean
    (a take not started in the calibration pose), with a warning naming them."""
    r = Rotation.concatenate(rs)
    dist = np.array([(r * r[i].inv()).magnitude().sum() for i in range(len(rs))])
    keep = np.rad2deg((r * r[int(np.argmin(dist))].inv()).magnitude()) <= outlier_deg  # near the medoid
    if keep.sum() < max(2, (len(rs) + 1) // 2):
        keep[:] = True
    for _ in range(3):
        close = np.rad2deg((r * r[keep].mean().inv()).magnitude()) <= outlier_deg
        if close.sum() < max(2, (len(rs) + 1) // 2) or (close == keep).all():
            break
        keep = close
    if not keep.all():
        left_out = ", ".join(n for n, k in zip(names, keep) if not k)
        log.warning("%s: %s differ by more than %g° from the other takes (not in the calibration pose?): left out", what, left_out, outlier_deg)
    return r[keep].mean()


def resolve_heading_mode(mode: str, magnetometer: bool, segments: set[str]) -> str:
    """``auto`` -> magnetometer where the filters used one and a torso sensor exists; a requested
    ``magnetometer`` without a torso sensor falls back to static_pose (nothing to share it with)."""
    shared = "torso" in segments and (magnetometer if mode == "auto" else mode == "magnetometer")
    if mode == "magnetometer" and "torso" not in segments:
        log.warning("heading 'magnetometer' needs a torso sensor: using static_pose")
    elif mode == "magnetometer" and not magnetometer:
        log.warning("heading 'magnetometer' requested but the filters did not use one: headings may differ")
    return "magnetometer" if shared else "static_pose"


def _angle_between(a: Rotation, b: Rotation) -> float:
    return float(np.rad2deg((a * b.inv()).magnitude()))


def calibrate_subject(
    recordings: list[Recording],
    nominal: dict[str, Rotation | None],
    magnetometer: bool,
    mode: str,
    cfg: CalibrationConfig,
) -> SubjectCalibration:
    """Mount every sensor of a subject on its segment (see the module docstring)."""
    segments = list(recordings[0].sensors)  # the table's order, not a set's: the metadata is reproducible
    mode = resolve_heading_mode(mode, magnetometer, set(segments))
    lengths = {}
    for r in recordings:
        start, end = _windows(r, cfg)
        lengths[r.name] = ((start.stop - start.start) / r.rate_hz, 0.0 if end is None else (end.stop - end.start) / r.rate_hz)
    short = [n for n, (a, _) in lengths.items() if a < cfg.static_min_s]
    if short:
        log.warning("no static start window of %.2f s in %s: calibrating from the first samples", cfg.static_min_s, ", ".join(short))

    names = [r.name for r in recordings]
    # 1. Tilt: nominal mounting turned to match gravity in the calibration pose, mean over takes.
    mounts: dict[str, Rotation] = {}
    for seg in segments:
        rs = []
        for r in recordings:
            start = _windows(r, cfg)[0]
            up_g = r.pose[seg].inv().apply([0.0, 0.0, 1.0])
            rs.append(align_tilt(nominal[seg] or Rotation.identity(), r.sensors[seg].up(start), up_g))
        mounts[seg] = _mean_rotation(rs, names, cfg.outlier_deg, f"{seg} tilt")
    calib = SubjectCalibration({s: _calibration(s, mounts[s], nominal[s]) for s in segments}, mode, lengths)

    # 2. Forward: the plane of shoulder flexion. With a shared (magnetic) heading the torso's axial
    # angle is fitted and the arm mountings follow in full from the pose; otherwise each arm sensor's.
    # Without a shared heading the forearm's forward follows from the elbow instead: the carrying
    # angle (elbow_angles' third angle) stays zero, so the forearm's axial angle minimising it
    # over all samples completes its mounting (it is seen wherever the elbow is bent).
    def turn(seg: str, eps: float, n: int) -> None:
        up_g = np.mean([r.pose[seg].inv().apply([0.0, 0.0, 1.0]) for r in recordings], axis=0)
        mounts[seg] = Rotation.from_rotvec(eps * up_g / np.linalg.norm(up_g)) * mounts[seg]
        calib.sensors[seg] = dataclasses.replace(
            _calibration(seg, mounts[seg], nominal[seg]), axial_correction_deg=float(np.rad2deg(eps)), functional_samples=n
        )

    if cfg.functional:
        for seg in ("torso",) if mode == "magnetometer" else ("upper_arm",):
            eps, n = _forward_correction(recordings, calib, seg, cfg)
            if n:
                turn(seg, eps, n)
        if mode == "static_pose":
            eps, n = _carry_correction(recordings, calib, mounts, cfg)
            turn("forearm", eps, n)
    if mode == "magnetometer":
        for seg in ("upper_arm", "forearm"):
            rs = []
            for r in recordings:
                start = _windows(r, cfg)[0]
                r_et = _without_drift(r, "torso", cfg)[start].mean() * mounts["torso"].inv()
                rs.append((r_et * r.pose[seg]).inv() * _without_drift(r, seg, cfg)[start].mean())
            calib.sensors[seg] = _calibration(seg, _mean_rotation(rs, names, cfg.outlier_deg, f"{seg} mounting"), nominal[seg])
    return calib


def _calibration(seg: str, r_gs: Rotation, nominal: Rotation | None) -> SensorCalibration:
    return SensorCalibration(seg, r_gs, _angle_between(r_gs, nominal or Rotation.identity()), 0.0, 0)


def _forward_correction(recordings: list[Recording], calib: SubjectCalibration, seg: str, cfg: CalibrationConfig) -> tuple[float, int]:
    """Axial angle (rad) that turns the upper arm's (seg's) torso-frame rate onto FORWARD_AXES."""
    omega, axes = [], []
    for r in recordings:
        if r.movement not in FORWARD_AXES:
            continue
        r_eg = segments_in_earth(r, calib, cfg)
        moving = "upper_arm" if seg == "torso" else seg
        w_e = r_eg[moving].apply(calib.sensors[moving].r_gs.apply(r.sensors[moving].gyr))
        r_et = r_eg.get("torso")
        if r_et is not None:
            w_e = w_e - r_et.apply(calib.sensors["torso"].r_gs.apply(r.sensors["torso"].gyr))
            w_t = r_et.inv().apply(w_e)
        else:
            w_t = w_e
        omega.append(w_t)
        axes.append(np.tile(FORWARD_AXES[r.movement], (len(w_t), 1)))
    if not omega:
        return 0.0, 0
    omega_t = np.concatenate(omega)
    eps = axial_angle(omega_t, np.concatenate(axes), np.array([0.0, 0.0, 1.0]), max_deg=cfg.max_axial_deg)
    return eps, len(omega_t)


def _carry_correction(
    recordings: list[Recording], calib: SubjectCalibration, mounts: dict[str, Rotation], cfg: CalibrationConfig
) -> tuple[float, int]:
    """Axial angle (rad) of the forearm mounting that makes the carrying angle least (squares)."""
    up_g = np.mean([r.pose["forearm"].inv().apply([0.0, 0.0, 1.0]) for r in recordings], axis=0)
    up_g /= np.linalg.norm(up_g)
    base = mounts["forearm"]
    r_eu = [segments_in_earth(r, calib, cfg)["upper_arm"] for r in recordings]

    def cost(eps: float) -> float:
        r_gs = Rotation.from_rotvec(eps * up_g) * base
        total = 0.0
        for r, eu in zip(recordings, r_eu):
            ef = _segment_in_earth(r, "forearm", r_gs, cfg)
            total += float(np.sum(elbow_angles(eu.inv() * ef)[:, 2] ** 2))
        return total

    lim = np.deg2rad(cfg.max_axial_deg)
    res = minimize_scalar(cost, bounds=(-lim, lim), method="bounded", options={"xatol": 1e-5})
    return float(res.x), int(sum(len(r.t) for r in recordings))


def _segment_in_earth(rec: Recording, seg: str, r_gs: Rotation, cfg: CalibrationConfig) -> Rotation:
    """static_pose heading: R_EG(t) of one segment with its heading found from the static windows."""
    start, end = _windows(rec, cfg)
    stream = rec.sensors[seg]
    r_es_g = stream.r_es * r_gs.inv()
    psi0 = heading(r_es_g[start], rec.pose[seg])
    t0 = float(rec.t[start].mean())
    psi1 = t1 = None
    if end is not None and cfg.drift_correction:
        psi1 = heading(r_es_g[end], rec.pose[seg])
        t1 = float(rec.t[end].mean())
    return segment_in_earth(stream.r_es, r_gs, heading_track(rec.t, t0, psi0, t1, psi1))


def _without_drift(rec: Recording, seg: str, cfg: CalibrationConfig) -> Rotation:
    """magnetometer heading: the filter's R_ES with a linear heading drift taken out, the one that
    turns the end window onto the start window (the same pose). It is counted from midway between
    the two windows: with a magnetometer neither end's heading is more trustworthy than the other,
    so each is turned halfway (the static start then reads the mean of both ends' headings)."""
    r_es = rec.sensors[seg].r_es
    start, end = _windows(rec, cfg)
    if end is None or not cfg.drift_correction:
        return r_es
    t0, t1 = float(rec.t[start].mean()), float(rec.t[end].mean())
    rate = heading(r_es[end], r_es[start].mean()) / (t1 - t0)
    return Rotation.from_rotvec(np.outer(-rate * (rec.t - 0.5 * (t0 + t1)), [0.0, 0.0, 1.0])) * r_es


def segments_in_earth(rec: Recording, calib: SubjectCalibration, cfg: CalibrationConfig) -> dict[str, Rotation]:
    """R_EG(t) of every segment of a recording in the shared earth frame (see module docstring)."""
    if calib.heading == "magnetometer":
        return {seg: _without_drift(rec, seg, cfg) * calib.sensors[seg].r_gs.inv() for seg in rec.sensors}
    return {seg: _segment_in_earth(rec, seg, calib.sensors[seg].r_gs, cfg) for seg in rec.sensors}


def recording_joint_angles(rec: Recording, calib: SubjectCalibration, cfg: CalibrationConfig) -> np.ndarray:
    """[N, 5] joint angles in rad (SFE, SAA, SEIR, EFE, FPS) of one recording."""
    r_eg = segments_in_earth(rec, calib, cfg)
    r_et = r_eg.get("torso", Rotation.identity(len(rec.t)))
    return arm_angles(r_et, r_eg["upper_arm"], r_eg["forearm"])


# --- the stage's work: tables in, reference table out --------------------------------------------

SOURCES = ("auto", "imu", "truth")
ANGLE_COLUMNS = tuple(f"{j}_deg" for j in MEASURED_JOINTS)
OUTPUT_COLUMNS = ("subject", "recording", "movement", "take", "step", "t", *ANGLE_COLUMNS)


@dataclasses.dataclass
class ReferenceConfig:
    """The ``reference`` section of params.yaml (values: conf/reference/default.yaml)."""

    rate_hz: float  # output rate = simulation step rate, Hz
    source: str  # auto (subject.yaml's reference_source) | imu | truth
    heading: str  # auto | magnetometer | static_pose (module docstring)
    lowpass_hz: float  # zero-phase low-pass of IMU joint angles before resampling; 0 = off
    calibration: CalibrationConfig

    def check(self, source: str | Path) -> None:
        """ConfigError naming ``source`` for impossible values."""
        if not self.rate_hz > 0:
            raise ConfigError(source, f"reference.rate_hz: must be positive, got {self.rate_hz}")
        if self.source not in SOURCES:
            raise ConfigError(source, f"reference.source: '{self.source}' is not one of {', '.join(SOURCES)}")
        if self.heading not in HEADING_MODES:
            raise ConfigError(source, f"reference.heading: '{self.heading}' is not one of {', '.join(HEADING_MODES)}")
        if self.lowpass_hz < 0:
            raise ConfigError(source, f"reference.lowpass_hz: must be >= 0, got {self.lowpass_hz}")
        c = self.calibration
        if not (c.static_max_s > 0 and c.static_min_s >= 0 and c.static_gyro_rad_s > 0 and c.max_axial_deg > 0 and c.outlier_deg > 0):
            raise ConfigError(
                source, "reference.calibration: static_max_s, static_gyro_rad_s, max_axial_deg, outlier_deg must be positive, static_min_s >= 0"
            )


def calibration_poses(subject_yaml: str | Path) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """(pose, per-movement overrides) in degrees declared in subject.yaml; empty (the zero pose)
    where absent. Parsed and checked by pipeline.imu.formats (``calibration_pose``: the pose held in
    the static windows at the start and end of each recording, missing joints 0;
    ``calibration_pose_overrides: {movement: {joint: deg}}`` changes it for one movement)."""
    spec = load_subject(Path(subject_yaml).parent)
    return dict(spec.calibration_pose), {m: dict(p) for m, p in spec.calibration_pose_overrides.items()}


def _columns(df: pd.DataFrame, cols: list[str], path: str | Path) -> np.ndarray:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise DataError(path, f"missing column '{missing[0]}'")
    x = df[cols].to_numpy(float)
    bad = ~np.isfinite(x)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DataError(path, f"column '{cols[col]}' row {row}: not a finite number")
    return x


def missing_arm_sensors(imu: pd.DataFrame, subject: str = "the subject") -> str | None:
    """Why a subject's processed IMU table gives no joint angles, or None: the reason names the
    segments it has where upper_arm or forearm is missing."""
    present = [s for s in SEGMENTS if f"{s}_acc_x" in imu.columns]
    if {"upper_arm", "forearm"} <= set(present):
        return None
    return (f"no arm sensors: joint angles need an upper_arm and a forearm sensor; {subject} has "
            f"{', '.join(present) or 'none'}")  # fmt: skip


def movement_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The rows of the four movements' recordings (the only ones calibrated and decomposed: the
    other tasks need not start at rest)."""
    return table[table["movement"].isin(MOVEMENTS)]


def load_recordings(
    imu: pd.DataFrame,
    ori: pd.DataFrame,
    rate_hz: float,
    pose: dict[str, float],
    overrides: dict[str, dict[str, float]],
    imu_path: str | Path = "imu table",
    ori_path: str | Path = "orientation table",
) -> list[Recording]:
    """Split the processed IMU and orientation tables (same rows) into Recordings of the four
    movements (recordings of other tasks are left out)."""
    reason = missing_arm_sensors(imu)
    if reason:
        raise DataError(imu_path, reason)
    segments = [s for s in ARM_SEGMENTS if f"{s}_acc_x" in imu.columns]
    for seg in segments:
        if f"{seg}_qw" not in ori.columns:
            raise DataError(ori_path, f"no {seg} orientation (column '{seg}_qw') though {imu_path} has a {seg} sensor")
    if len(imu) != len(ori) or not (imu["recording"].to_numpy() == ori["recording"].to_numpy()).all():
        raise DataError(ori_path, f"rows do not match {imu_path} (recording labels differ)")
    if not np.allclose(imu["t"].to_numpy(float), ori["t"].to_numpy(float), atol=1e-6):
        raise DataError(ori_path, f"column 't' does not match {imu_path}")
    keep = imu["movement"].isin(MOVEMENTS).to_numpy()
    imu, ori = imu[keep], ori[keep]
    recs = []
    for name, idx in imu.groupby("recording", sort=False).indices.items():
        im, orr = imu.iloc[idx], ori.iloc[idx]
        movement = str(im["movement"].iloc[0])
        sensors = {}
        for seg in segments:
            q = _columns(orr, [f"{seg}_q{a}" for a in "wxyz"], ori_path)
            bias_cols = [f"{seg}_bias_{a}" for a in "xyz"]
            bias = _columns(orr, bias_cols, ori_path) if bias_cols[0] in orr.columns else 0.0
            sensors[seg] = SensorStream(
                Rotation.from_quat(q, scalar_first=True),
                _columns(im, [f"{seg}_gyr_{a}" for a in "xyz"], imu_path) - bias,
            )
        p = {**pose, **overrides.get(movement, {})}
        all_pose = pose_rotations(p)
        t = im["t"].to_numpy(float)
        recs.append(Recording(str(name), movement, int(im["take"].iloc[0]), t - t[0], rate_hz, sensors, {s: all_pose[s] for s in segments}))
    if not recs:
        raise DataError(imu_path, f"no recordings of the movements ({', '.join(MOVEMENTS)})")
    return recs


def nominal_mountings(meta: dict[str, Any], segments: list[str]) -> dict[str, Rotation | None]:
    out: dict[str, Rotation | None] = {}
    for seg in segments:
        w = (meta.get("sensors", {}).get(seg) or {}).get("mounting_wxyz")
        out[seg] = None if w is None else Rotation.from_quat(w, scalar_first=True)
    return out


def _rows(subject: str, rec_name: str, movement: str, take: int, t: np.ndarray, q_deg: np.ndarray, cfg: ReferenceConfig, cutoff: float) -> pd.DataFrame:
    t_new, q_new = resample(t, q_deg, cfg.rate_hz, cutoff)
    df = pd.DataFrame({c: q_new[:, i] for i, c in enumerate(ANGLE_COLUMNS)})
    df.insert(0, "t", t_new)
    df.insert(0, "step", np.arange(len(t_new), dtype=np.int64))
    df.insert(0, "take", np.int64(take))
    df.insert(0, "movement", movement)
    df.insert(0, "recording", rec_name)
    df.insert(0, "subject", subject)
    return df[list(OUTPUT_COLUMNS)]


def read_table(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A previous stage's parquet table and its metadata; DataError naming ``path`` if it is missing."""
    if not path.exists():
        raise DataError(path, "input table not found (run the previous stage)")
    return pd.read_parquet(path), read_parquet_metadata(path)


def reference_source(cfg: ReferenceConfig, subject_yaml: Path) -> str:
    """``reference.source``, or subject.yaml's ``reference_source`` (default imu) where it is auto."""
    if cfg.source != "auto":
        return cfg.source
    if not subject_yaml.exists():
        raise ConfigError(subject_yaml, "subject description not found")
    source = (yaml.safe_load(read_text(subject_yaml)) or {}).get("reference_source", "imu")
    if source not in ("imu", "truth"):
        raise ConfigError(subject_yaml, f"reference_source: '{source}' is not imu or truth")
    return source


@dataclasses.dataclass
class SubjectAngles:
    """A subject's full-rate joint angles from its fused orientations: per recording (in the tables'
    order) the recording and its angles [N, 5] rad (MEASURED_JOINTS), the sample rate (Hz), the
    calibration poses (deg) and the calibration found."""

    recordings: list[Recording]
    angles_rad: list[np.ndarray]
    rate_hz: float
    pose: dict[str, float]
    overrides: dict[str, dict[str, float]]
    calibration: SubjectCalibration


def subject_angles(
    imu: pd.DataFrame, imu_meta: dict[str, Any], ori: pd.DataFrame, ori_meta: dict[str, Any],
    subject_yaml: str | Path, cfg: ReferenceConfig, imu_path: str | Path = "imu table", ori_path: str | Path = "orientation table",
) -> SubjectAngles:
    """Calibrate a subject's sensors and decompose every recording of the four movements into joint
    angles (the other tasks need not start at rest, which the calibration needs), at the
    recordings' rate, before any filtering (the reference low-passes and resamples them; the tremor
    stage identifies the tremor in them)."""
    rate = float(ori_meta.get("sample_rate_hz") or imu_meta.get("sample_rate_hz") or 0)
    if not rate > 0:
        raise DataError(ori_path, "metadata lacks a positive sample_rate_hz")
    pose, overrides = calibration_poses(subject_yaml)
    recs = load_recordings(imu, ori, rate, pose, overrides, imu_path, ori_path)
    segments = list(recs[0].sensors)
    calib = calibrate_subject(recs, nominal_mountings(imu_meta, segments), bool(ori_meta.get("magnetometer")), cfg.heading, cfg.calibration)
    angles = [recording_joint_angles(r, calib, cfg.calibration) for r in recs]
    return SubjectAngles(recs, angles, rate, pose, overrides, calib)


def empty_reference(subject: str, cfg: ReferenceConfig, source: str, reason: str) -> tuple[pd.DataFrame, dict[str, Any]]:
    """A valid reference table with no rows, for a subject whose recordings give no reference;
    its metadata says why (``empty_reason``). Training on it is refused (pipeline.sim.references)."""
    dtypes = {"take": "int64", "step": "int64", "t": "float64", **dict.fromkeys(ANGLE_COLUMNS, "float64")}
    table = pd.DataFrame({c: pd.Series(dtype=dtypes.get(c, "object")) for c in OUTPUT_COLUMNS})
    log.warning("%s: empty reference: %s", subject, reason)
    return table, {"subject": subject, "rate_hz": cfg.rate_hz, "source": source, "empty_reason": reason}


def reference_from_imu(
    subject: str, imu: pd.DataFrame, imu_meta: dict[str, Any], ori: pd.DataFrame, ori_meta: dict[str, Any],
    subject_yaml: str | Path, cfg: ReferenceConfig, imu_path: str | Path = "imu table", ori_path: str | Path = "orientation table",
) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The reference table and metadata of one subject from its IMU and orientation tables; an
    empty table (``empty_reference``) where it has no upper_arm and forearm sensors or no
    recording of the four movements."""
    reason = missing_arm_sensors(imu, subject)
    if reason is None and movement_rows(imu).empty:
        reason = f"no movement recordings: the reference follows the four movements ({', '.join(MOVEMENTS)}); {subject} has none"
    if reason:
        return empty_reference(subject, cfg, "imu", reason)
    a = subject_angles(imu, imu_meta, ori, ori_meta, subject_yaml, cfg, imu_path, ori_path)
    parts = [_rows(subject, r.name, r.movement, r.take, r.t, np.rad2deg(q), cfg, cfg.lowpass_hz)
             for r, q in zip(a.recordings, a.angles_rad)]
    meta = {
        "subject": subject, "rate_hz": cfg.rate_hz, "source": "imu",
        "calibration_pose_deg": a.pose, "calibration_pose_overrides_deg": a.overrides, "calibration": a.calibration.as_dict(),
        "torso": "sensor" if "torso" in a.recordings[0].sensors else "assumed upright and still (no torso sensor)",
    }
    return pd.concat(parts, ignore_index=True), meta


def read_truth_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t [N] s from 0, q [N, 5] deg) of a ``*.truth.csv`` (pipeline.imu.ingest.read_truth)."""
    df = read_truth(path)
    t = df["time"].to_numpy()
    return t - t[0], df[list(ANGLE_COLUMNS)].to_numpy()


def truth_recordings(raw_dir: str | Path) -> Iterator[tuple[str, str, int, np.ndarray, np.ndarray, Path]]:
    """``(name, movement, take, t s, q deg [T, 5], path)`` of every ``raw_dir/*.truth.csv``, by name;
    DataError when there is none (the reference source is ``truth``)."""
    raw_dir = Path(raw_dir)
    files = sorted(raw_dir.glob("*.truth.csv"))
    if not files:
        raise DataError(raw_dir, "reference source is 'truth' but there is no *.truth.csv")
    for f in files:
        name = f.name[: -len(".truth.csv")]
        movement, take = parse_recording_name(name, f)
        t, q = read_truth_csv(f)
        yield name, movement, take, t, q, f


def reference_from_truth(subject: str, raw_dir: str | Path, cfg: ReferenceConfig) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The reference table from the four movements' ``raw/<subject>/*.truth.csv`` (resampled, no
    filtering); an empty one (``empty_reference``) where no truth file is of a movement."""
    parts = [_rows(subject, name, movement, take, t, q, cfg, 0.0)
             for name, movement, take, t, q, _ in truth_recordings(raw_dir) if is_movement(movement)]
    if not parts:
        return empty_reference(subject, cfg, "truth", f"no movement recordings: no *.truth.csv of the four movements ({', '.join(MOVEMENTS)})")
    return pd.concat(parts, ignore_index=True), {"subject": subject, "rate_hz": cfg.rate_hz, "source": "truth"}
