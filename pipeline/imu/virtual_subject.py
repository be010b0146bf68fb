"""A seeded virtual subject: a kinematic right arm performing the paper's four movements, and what
three strapped-on IMUs would have measured.

Model (frames and joint angles of pipeline/arm.py):
  * Joint angles q(t) = (SFE, SAA, SEIR, EFE, FPS): a static pose (~1 s), four minimum-jerk
    excursions of the movement's primary joint separated by short holds, a static pose (~1 s).
    The static pose is the subject's calibration pose (drawn once, declared in subject.yaml as
    ``calibration_pose`` and, for shoulder_rotation with the elbow at ~90°,
    ``calibration_pose_overrides``), taken again by each take within ±1° per joint.
    The other joints co-move a few degrees (a coupling to the primary joint plus a slow wobble,
    both zero in the static parts). |SAA| stays <= 75°, away from the Euler singularity at 90°.
  * The torso stands on the floor (torso-frame origin) with a random heading and sways ~0.5°
    about the floor point; segment orientations R_EU = R_ET·R_TU(q), R_EF = R_EU·R_UF(q).
  * Three IMUs (torso/scapula, lateral upper arm, lateral forearm) at fixed points of their
    segments. True sensor orientation = segment · nominal mounting · misalignment (3-8°, random,
    NOT written to subject.yaml, which gives the nominal mounting only).
  * Signals, evaluated on a 1 kHz grid and then sampled at the output rate:
      gyro  ω_s = body angular rate of the sensor (rad/s, sensor frame, central difference of R),
      acc   f_s = R_ES^T (p̈ + g ẑ)  (specific force of the mounting point, m/s², sensor frame),
      mag   m_s = R_ES^T B_E        (earth field 49 µT, inclination 64°; earth x magnetic north, z up),
    plus white noise, a constant gyro bias (0.5-1 °/s per axis) and a small accelerometer bias.
  * Optional tremor (``GeneratorConfig.tremor``, a ``VirtualTremor``): on the tremor axes,
      Δq_j(t) = e(t)·(1 + m·sin(2π f_m t + ψ))·A_j·[sin(2π f t + φ_j) + h·sin(2π·2f t + φ2_j)]  (deg)
    with e(t) the movement's envelope (0 in the static calibration windows, ramping to 1 over
    0.5 s at the motion's start and end: the subject holds still for the calibration pose),
    phases drawn per take. The truth angles include it (they are what the arm did); the tremor's
    parameters and, per joint, the amplitude an ideal identification reports (the mean of the
    fundamental's envelope where e = 1, deg) go to ``tremor.truth.yaml``.
Everything random comes from one ``np.random.Generator(seed)``: the same seed gives the same files.

CLI: ``python -m pipeline.imu.virtual_subject --out raw/virtual_01 --seed 1``
     ``python -m pipeline.imu.virtual_subject --out raw/virtual_02 --seed 2 --tremor``
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.spatial.transform import Rotation

from pipeline import arm
from pipeline.imu.formats import (
    MOVEMENTS,
    TRUTH_COLUMNS,
    UNIT_TO_SI,
    Body,
    SensorSpec,
    SubjectSpec,
    Units,
    write_subject,
)
from pipeline.io import atomic_dir, fix_file_modes

GRAVITY = 9.81  # m/s^2, the generator's local gravity

# Nominal sensor axes expressed in the segment frame (columns x_s, y_s, z_s).
#   torso (on the back, scapula): x_s up, y_s left, z_s posterior (out of the skin)
#   upper arm / forearm (lateral): x_s down the segment, y_s anterior, z_s lateral (out of the skin)
_BACK = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
_LATERAL = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def _wxyz(r: Rotation) -> tuple[float, float, float, float]:
    x, y, z, w = r.as_quat(canonical=True)  # w >= 0
    return (float(w), float(x), float(y), float(z))


@dataclass(frozen=True)
class VirtualSensor:
    """An IMU of the virtual subject: position in its segment frame (m, from the torso origin, the
    shoulder centre or the elbow centre), nominal mounting matrix (segment <- sensor), CSV units."""

    id: str
    segment: str
    position_m: tuple[float, float, float]
    mounting: tuple[tuple[float, float, float], ...]
    units: Units = field(default_factory=lambda: Units(mag="uT"))

    @property
    def mounting_rotation(self) -> Rotation:
        return Rotation.from_matrix(np.array(self.mounting))


DEFAULT_SENSORS: tuple[VirtualSensor, ...] = (
    # The torso sensor reports g and deg/s, to exercise the unit conversion of ingest.
    VirtualSensor("imu1", "torso", (-0.11, -0.16, 1.36), tuple(map(tuple, _BACK)), Units("g", "deg/s", "uT")),
    VirtualSensor("imu2", "upper_arm", (0.0, -0.045, -0.24), tuple(map(tuple, _LATERAL))),
    VirtualSensor("imu3", "forearm", (0.0, -0.035, -0.26), tuple(map(tuple, _LATERAL))),
)


@dataclass(frozen=True)
class NoiseModel:
    """Sensor errors (SI units): white-noise σ per sample, constant biases, mounting misalignment."""

    acc_sigma: float = 0.03  # m/s^2
    gyr_sigma: float = 0.004  # rad/s (~0.23 °/s)
    mag_sigma: float = 0.3  # µT
    gyr_bias_deg_s: tuple[float, float] = (0.5, 1.0)  # |bias| per axis, uniform, random sign
    acc_bias: float = 0.03  # m/s^2 per axis, uniform ±
    misalignment_deg: tuple[float, float] = (3.0, 8.0)  # rotation angle, uniform; random axis


@dataclass(frozen=True)
class VirtualTremor:
    """Tremor added to the joint angles (see the module docstring): fundamental ``frequency_hz``,
    second harmonic (2f) at ``harmonic_ratio`` of the fundamental's amplitude, peak amplitude of the
    fundamental per joint (deg; joints absent carry no tremor), amplitude modulation of depth
    ``modulation_depth`` at ``modulation_hz``."""

    frequency_hz: float = 5.2
    harmonic_ratio: float = 0.1
    amplitude_deg: tuple[tuple[str, float], ...] = (("SFE", 0.8), ("EFE", 2.0))
    modulation_depth: float = 0.3
    modulation_hz: float = 0.25

    @property
    def amplitudes(self) -> dict[str, float]:
        return dict(self.amplitude_deg)


@dataclass(frozen=True)
class GeneratorConfig:
    sample_rate_hz: float = 100.0
    takes: int = 2
    internal_rate_hz: float = 1000.0
    with_mag: bool = True
    field_uT: float = 49.0
    inclination_deg: float = 64.0
    sway_deg: float = 0.5
    pose_deviation_deg: float = 1.0  # each take's rest pose: the declared one ± this, per joint, uniform
    noise: NoiseModel = field(default_factory=NoiseModel)
    sensors: tuple[VirtualSensor, ...] = DEFAULT_SENSORS
    tremor: VirtualTremor | None = None


# --- joint trajectories ------------------------------------------------------------------------

_J = {name: i for i, name in enumerate(arm.MEASURED_JOINTS)}

#: The subject's calibration pose: each joint uniform in its range (deg); shoulder_rotation starts
#: with the elbow at ~90° and the shoulder near neutral rotation instead.
CALIBRATION_POSE_RANGE_DEG = {"SFE": (0.0, 4.0), "SAA": (-9.0, -5.0), "SEIR": (0.0, 8.0), "EFE": (5.0, 12.0), "FPS": (0.0, 10.0)}
ROTATION_POSE_RANGE_DEG = {"SEIR": (-3.0, 3.0), "EFE": (85.0, 95.0)}


def draw_calibration_pose(rng: np.random.Generator) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """(calibration_pose, calibration_pose_overrides) of a subject, deg, rounded to 0.1° (as declared)."""

    def draw(ranges: dict[str, tuple[float, float]]) -> dict[str, float]:
        return {j: round(float(rng.uniform(lo, hi)), 1) for j, (lo, hi) in ranges.items()}

    return draw(CALIBRATION_POSE_RANGE_DEG), {"shoulder_rotation": draw(ROTATION_POSE_RANGE_DEG)}


def pose_vector(movement: str, pose: dict[str, float], overrides: dict[str, dict[str, float]]) -> np.ndarray:
    """[5] deg (MEASURED_JOINTS order) of the calibration pose of ``movement``; missing joints 0."""
    p = {**pose, **overrides.get(movement, {})}
    return np.array([p.get(j, 0.0) for j in arm.MEASURED_JOINTS])


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 0 -> 1 for tau in [0, 1] (clipped outside)."""
    s = np.clip(tau, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def keyframe_curve(t: np.ndarray, times: list[float], values: list[float]) -> np.ndarray:
    """Piecewise minimum-jerk curve through (times[i], values[i]); constant before/after."""
    out = np.full_like(t, values[0], dtype=float)
    for (t0, v0), (t1, v1) in zip(zip(times[:-1], values[:-1]), zip(times[1:], values[1:])):
        if v1 != v0:
            out += (v1 - v0) * min_jerk((t - t0) / (t1 - t0))
    return out


@dataclass(frozen=True)
class MovementPlan:
    """Timing and joint targets of one recording, in seconds and degrees."""

    duration_s: float
    rest_deg: np.ndarray  # [5]
    primary: int  # index into MEASURED_JOINTS
    key_times: list[float]
    key_values: list[float]  # primary joint, absolute degrees
    coupling_deg: np.ndarray  # [5] other joints' excursion per unit of the primary's excursion
    wobble_deg: np.ndarray  # [5] amplitude
    wobble_hz: np.ndarray  # [5]
    wobble_phase: np.ndarray  # [5]
    motion_window: tuple[float, float]


def plan_movement(
    movement: str, rng: np.random.Generator, pose_deg: np.ndarray | None = None, deviation_deg: float = 1.0
) -> MovementPlan:
    """Random but realistic plan of one take of ``movement`` (one of formats.MOVEMENTS), resting in
    ``pose_deg`` [5] (deg; None: a freshly drawn calibration pose) ± ``deviation_deg`` per joint."""
    u = rng.uniform
    if pose_deg is None:
        pose_deg = pose_vector(movement, *draw_calibration_pose(rng))
    rest = np.asarray(pose_deg, dtype=float) + u(-deviation_deg, deviation_deg, 5)
    coupling = rng.normal(0.0, 2.0, 5)
    # Excursions of the primary joint from its rest value (deg); the last returns to rest.
    if movement == "shoulder_flexion":
        primary = _J["SFE"]
        excursions = [u(95, 120), 0.0, -u(20, 35), 0.0]  # flexion, then extension
        coupling[_J["EFE"]] += 6.0  # the elbow bends a little while the arm is raised
    elif movement == "shoulder_abduction":
        primary = _J["SAA"]
        excursions = [-u(58, 72), 0.0, -u(55, 72), 0.0]
        excursions = [max(e, -75.0 - rest[primary]) for e in excursions]  # SAA >= -75°
        coupling[_J["SFE"]] += 5.0
    elif movement == "shoulder_rotation":
        primary = _J["SEIR"]  # from the elbow-at-90° pose, upper arm by the side
        excursions = [u(40, 55), -u(40, 55), u(35, 50), 0.0]  # external, internal, external
    elif movement == "elbow_flexion":
        primary = _J["EFE"]
        peaks = [u(115, 130), 0.0, u(110, 128), 0.0]  # absolute elbow angles
        excursions = [p - rest[primary] if p else 0.0 for p in peaks]
        coupling[_J["FPS"]] -= 8.0  # slight supination while flexing
    else:
        raise ValueError(f"unknown movement {movement!r}")
    coupling[primary] = 0.0

    start_static = u(0.9, 1.2)
    times, values = [start_static], [rest[primary]]
    t = start_static
    for i, excursion in enumerate(excursions):
        t += u(1.0, 1.5)  # minimum-jerk move
        times.append(t)
        values.append(rest[primary] + excursion)
        if i < len(excursions) - 1:
            t += u(0.15, 0.35)  # short hold
            times.append(t)
            values.append(rest[primary] + excursion)
    end_motion = t
    duration = float(np.clip(end_motion + u(0.9, 1.2), 6.0, 10.0))
    wobble = rng.uniform(0.5, 2.0, 5)
    wobble[primary] = 0.0
    return MovementPlan(
        duration_s=duration,
        rest_deg=rest,
        primary=primary,
        key_times=times,
        key_values=values,
        coupling_deg=coupling,
        wobble_deg=wobble,
        wobble_hz=rng.uniform(0.2, 0.6, 5),
        wobble_phase=rng.uniform(0, 2 * np.pi, 5),
        motion_window=(start_static, end_motion),
    )


def motion_envelope(plan: MovementPlan, t: np.ndarray, ramp: float = 0.5) -> np.ndarray:
    """0 in the static parts, 1 in the motion, minimum-jerk ramps of ``ramp`` s in between."""
    t0, t1 = plan.motion_window
    return min_jerk((t - t0) / ramp) * (1.0 - min_jerk((t - (t1 - ramp)) / ramp))


@dataclass(frozen=True)
class TremorDraw:
    """One take's tremor phases (rad): per MEASURED_JOINTS joint, fundamental and harmonic, and the
    modulation's."""

    phase1: np.ndarray
    phase2: np.ndarray
    modulation_phase: float


def draw_tremor(rng: np.random.Generator) -> TremorDraw:
    return TremorDraw(rng.uniform(0, 2 * np.pi, 5), rng.uniform(0, 2 * np.pi, 5), float(rng.uniform(0, 2 * np.pi)))


def tremor_angles_deg(tremor: VirtualTremor, draw: TremorDraw, envelope: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Δq [N, 5] deg, the fundamental's envelope [N] per unit amplitude) of the tremor at times t (s)."""
    amp = np.array([tremor.amplitudes.get(j, 0.0) for j in arm.MEASURED_JOINTS])
    mod = envelope * (1.0 + tremor.modulation_depth * np.sin(2 * np.pi * tremor.modulation_hz * t + draw.modulation_phase))
    w = 2 * np.pi * tremor.frequency_hz * t[:, None]
    wave = np.sin(w + draw.phase1) + tremor.harmonic_ratio * np.sin(2 * w + draw.phase2)
    return mod[:, None] * amp * wave, mod


def joint_angles_deg(plan: MovementPlan, t: np.ndarray) -> np.ndarray:
    """q(t) [N, 5] in degrees (SFE, SAA, SEIR, EFE, FPS) for times t (s), without tremor."""
    primary = keyframe_curve(t, plan.key_times, plan.key_values)
    peak = np.max(np.abs(np.array(plan.key_values) - plan.rest_deg[plan.primary]))
    progress = (primary - plan.rest_deg[plan.primary]) / peak  # signed, 0 in the static parts
    envelope = motion_envelope(plan, t)
    wobble = envelope[:, None] * plan.wobble_deg * np.sin(2 * np.pi * plan.wobble_hz * t[:, None] + plan.wobble_phase)
    wobble -= envelope[:, None] * plan.wobble_deg * np.sin(plan.wobble_phase)  # start each wobble at 0
    q = plan.rest_deg + progress[:, None] * plan.coupling_deg + wobble
    q[:, plan.primary] = primary
    return q


# --- kinematics and sensor signals -------------------------------------------------------------


def torso_orientation(t: np.ndarray, heading_rad: float, sway_deg: float, rng: np.random.Generator) -> Rotation:
    """R_ET(t): heading about earth z, then a slow sway about the floor point (x and y)."""
    amp = np.deg2rad(sway_deg) * rng.uniform(0.5, 1.0, 2)
    freq = rng.uniform(0.12, 0.3, 2)
    phase = rng.uniform(0, 2 * np.pi, 2)
    rotvec = np.zeros((len(t), 3))
    rotvec[:, :2] = amp * (np.sin(2 * np.pi * freq * t[:, None] + phase) - np.sin(phase))
    return Rotation.from_euler("z", heading_rad) * Rotation.from_rotvec(rotvec)


def body_rate(r: Rotation, dt: float) -> np.ndarray:
    """Angular velocity in the body frame (rad/s) by central differences of R (end points one-sided)."""
    n = len(r)
    w = np.empty((n, 3))
    w[1:-1] = (r[:-2].inv() * r[2:]).as_rotvec() / (2 * dt)
    w[0] = (r[0].inv() * r[1]).as_rotvec() / dt
    w[-1] = (r[-2].inv() * r[-1]).as_rotvec() / dt
    return w


def second_derivative(p: np.ndarray, dt: float) -> np.ndarray:
    """d²p/dt² along axis 0 by central differences (one-sided at the ends)."""
    return np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)


def ideal_signals(
    q_deg: np.ndarray,
    r_et: Rotation,
    dt: float,
    sensors: tuple[VirtualSensor, ...],
    misalignment: dict[str, Rotation],
    field_earth_uT: np.ndarray,
) -> dict[str, dict[str, np.ndarray]]:
    """Noise-free gyro (rad/s), specific force (m/s²) and field (µT) of each sensor, sensor frame."""
    q = np.deg2rad(q_deg)
    r_tu, r_tf = arm.segment_rotations(q)
    seg_rot = {"torso": r_et, "upper_arm": r_et * r_tu, "forearm": r_et * r_tf}
    shoulder = r_et.apply(arm.SHOULDER_CENTRE)
    elbow = shoulder + seg_rot["upper_arm"].apply([0.0, 0.0, -arm.UPPER_ARM_LENGTH])
    origin = {"torso": np.zeros_like(shoulder), "upper_arm": shoulder, "forearm": elbow}
    out = {}
    for s in sensors:
        r_es = seg_rot[s.segment] * s.mounting_rotation * misalignment[s.id]
        p = origin[s.segment] + seg_rot[s.segment].apply(np.array(s.position_m))
        f_earth = second_derivative(p, dt) + np.array([0.0, 0.0, GRAVITY])
        out[s.id] = {
            "gyr": body_rate(r_es, dt),
            "acc": r_es.inv().apply(f_earth),
            "mag": r_es.inv().apply(field_earth_uT),
        }
    return out


@dataclass(frozen=True)
class SensorErrors:
    """Per-sensor constants of one subject (SI): gyro/acc bias and the true mounting error."""

    gyr_bias: np.ndarray
    acc_bias: np.ndarray
    misalignment: Rotation


def draw_sensor_errors(sensors: tuple[VirtualSensor, ...], noise: NoiseModel, rng: np.random.Generator) -> dict[str, SensorErrors]:
    out = {}
    for s in sensors:
        lo, hi = noise.gyr_bias_deg_s
        gyr_bias = np.deg2rad(rng.uniform(lo, hi, 3)) * rng.choice([-1.0, 1.0], 3)
        axis = rng.normal(size=3)
        angle = np.deg2rad(rng.uniform(*noise.misalignment_deg))
        out[s.id] = SensorErrors(
            gyr_bias=gyr_bias,
            acc_bias=rng.uniform(-noise.acc_bias, noise.acc_bias, 3),
            misalignment=Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle),
        )
    return out


@dataclass
class SimulatedRecording:
    """One simulated take at the output rate: times (s), true joint angles (deg), true sensor
    orientations (sensor -> earth) and the measured signals in SI units (sensor frame)."""

    t: np.ndarray
    q_deg: np.ndarray
    orientation: dict[str, Rotation]
    signals: dict[str, dict[str, np.ndarray]]
    torso: Rotation
    tremor_envelope: np.ndarray | None = None  # [N] the fundamental's envelope per unit amplitude
    tremor_on: np.ndarray | None = None  # [N] bool, the movement's envelope is 1


def simulate_recording(
    movement: str,
    cfg: GeneratorConfig,
    errors: dict[str, SensorErrors],
    heading_rad: float,
    rng: np.random.Generator,
    pose_deg: np.ndarray | None = None,
) -> SimulatedRecording:
    """Plan and simulate one take of ``movement`` (resting in ``pose_deg`` ± cfg.pose_deviation_deg,
    see plan_movement); signals include noise and biases."""
    plan = plan_movement(movement, rng, pose_deg, cfg.pose_deviation_deg)
    k = int(round(cfg.internal_rate_hz / cfg.sample_rate_hz))
    dt = 1.0 / (k * cfg.sample_rate_hz)
    n_out = int(round(plan.duration_s * cfg.sample_rate_hz))
    # Fine grid with one sample of margin either side, so that derivatives are central at the ends.
    t_fine = (np.arange((n_out - 1) * k + 3) - 1) * dt
    q_fine = joint_angles_deg(plan, t_fine)
    mod = on = None
    if cfg.tremor is not None:
        envelope = motion_envelope(plan, t_fine)
        dq, mod = tremor_angles_deg(cfg.tremor, draw_tremor(rng), envelope, t_fine)
        q_fine += dq
        on = envelope >= 1.0 - 1e-9
    r_et = torso_orientation(t_fine, heading_rad, cfg.sway_deg, rng)
    incl = np.deg2rad(cfg.inclination_deg)
    field_earth = cfg.field_uT * np.array([np.cos(incl), 0.0, -np.sin(incl)])  # x north, z up
    misalignment = {sid: e.misalignment for sid, e in errors.items()}
    ideal = ideal_signals(q_fine, r_et, dt, cfg.sensors, misalignment, field_earth)
    pick = 1 + k * np.arange(n_out)
    q_tu, q_tf = arm.segment_rotations(np.deg2rad(q_fine[pick]))
    seg_rot = {"torso": r_et[pick], "upper_arm": r_et[pick] * q_tu, "forearm": r_et[pick] * q_tf}
    nz = cfg.noise
    signals, orientation = {}, {}
    for s in cfg.sensors:
        e, sig = errors[s.id], ideal[s.id]
        orientation[s.id] = seg_rot[s.segment] * s.mounting_rotation * e.misalignment
        signals[s.id] = {
            "acc": sig["acc"][pick] + e.acc_bias + rng.normal(0, nz.acc_sigma, (n_out, 3)),
            "gyr": sig["gyr"][pick] + e.gyr_bias + rng.normal(0, nz.gyr_sigma, (n_out, 3)),
        }
        if cfg.with_mag and s.units.mag is not None:
            signals[s.id]["mag"] = sig["mag"][pick] + rng.normal(0, nz.mag_sigma, (n_out, 3))
    return SimulatedRecording(
        t=t_fine[pick], q_deg=q_fine[pick], orientation=orientation, signals=signals, torso=r_et[pick],
        tremor_envelope=None if mod is None else mod[pick], tremor_on=None if on is None else on[pick],
    )  # fmt: skip


def recording_tables(rec: SimulatedRecording, cfg: GeneratorConfig) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(CSV table in the sensors' declared units, truth table in degrees) of a simulated take."""
    columns: dict[str, np.ndarray] = {"time": rec.t}
    for s in cfg.sensors:
        for quantity, v in rec.signals[s.id].items():
            v = v / UNIT_TO_SI[quantity][getattr(s.units, quantity)]
            for i, axis in enumerate("xyz"):
                columns[f"{s.id}_{quantity}_{axis}"] = v[:, i]
    truth = pd.DataFrame({"time": rec.t, **{c: rec.q_deg[:, i] for i, c in enumerate(TRUTH_COLUMNS)}})
    return pd.DataFrame(columns), truth


def subject_spec(
    name: str,
    cfg: GeneratorConfig,
    seed: int,
    calibration_pose: dict[str, float] | None = None,
    calibration_pose_overrides: dict[str, dict[str, float]] | None = None,
) -> SubjectSpec:
    """The subject.yaml of a virtual subject: nominal mountings only (the misalignment is hidden),
    and the declared calibration pose (deg)."""
    sensors = []
    for s in cfg.sensors:
        units = s.units if cfg.with_mag else dataclasses.replace(s.units, mag=None)
        acc_range = 16.0 * 9.80665 / UNIT_TO_SI["acc"][units.acc]
        gyr_range = np.deg2rad(2000.0) / UNIT_TO_SI["gyr"][units.gyr]
        sensors.append(
            SensorSpec(
                id=s.id,
                segment=s.segment,
                units=units,
                mounting_wxyz=tuple(round(v, 6) + 0.0 for v in _wxyz(s.mounting_rotation)),  # type: ignore[arg-type]
                position_m=s.position_m,
                acc_range=round(float(acc_range), 4),
                gyr_range=round(float(gyr_range), 4),
                model="virtual IMU (pipeline.imu.virtual_subject)",
            )
        )
    return SubjectSpec(
        name=name,
        sample_rate_hz=cfg.sample_rate_hz,
        sensors=tuple(sensors),
        body=Body(height_m=1.78, mass_kg=81.5, upper_arm_length_m=arm.UPPER_ARM_LENGTH, forearm_length_m=arm.FOREARM_LENGTH),
        reference_source="imu",
        description=(
            f"Virtual subject generated by `python -m pipeline.imu.virtual_subject --seed {seed}"
            + (" --tremor" if cfg.tremor is not None else "") + "`: "
            "right arm, four movements x two takes; truth joint angles in *.truth.csv. "
            "Mountings are nominal; the true ones differ by a few degrees. Each take rests within "
            f"{cfg.pose_deviation_deg:g} deg per joint of the calibration pose."
            + (
                f" Tremor at {cfg.tremor.frequency_hz:g} Hz on {', '.join(cfg.tremor.amplitudes)} during the movements"
                " (generator --tremor; parameters in tremor.truth.yaml; truth angles include it)."
                if cfg.tremor is not None else ""
            )
        ),
        calibration_pose=calibration_pose or {},
        calibration_pose_overrides=calibration_pose_overrides or {},
    )


TREMOR_TRUTH_FILE = "tremor.truth.yaml"


def tremor_truth_yaml(tremor: VirtualTremor, envelope_on: np.ndarray, seed: int) -> str:
    """``tremor.truth.yaml``: the generator's tremor; ``amplitude_deg`` per joint is A_j times the
    mean modulation where the movement's envelope is 1 (what the identification reports), the
    ``peak_amplitude_deg`` A_j itself."""
    mean_mod = float(np.mean(envelope_on))
    amps = tremor.amplitudes
    doc = {
        "generator": f"python -m pipeline.imu.virtual_subject --seed {seed} --tremor",
        "frequency_hz": tremor.frequency_hz,
        "harmonic_hz": 2 * tremor.frequency_hz,
        "harmonic_ratio": tremor.harmonic_ratio,
        "modulation_depth": tremor.modulation_depth,
        "modulation_hz": tremor.modulation_hz,
        "axes": [j for j in arm.MEASURED_JOINTS if amps.get(j, 0.0) > 0],
        "peak_amplitude_deg": {j: float(a) for j, a in amps.items()},
        "amplitude_deg": {j: round(float(a) * mean_mod, 4) for j, a in amps.items()},
    }
    return yaml.safe_dump(doc, sort_keys=False)


def write_recording_csv(df: pd.DataFrame, path: Path) -> None:
    fmt = {"time": "%.4f"}
    formats = [fmt.get(c, "%.2f" if "_mag_" in c else "%.5f" if "_gyr_" in c else "%.4f") for c in df.columns]
    with path.open("w") as f:
        f.write(",".join(df.columns) + "\n")
        np.savetxt(f, df.to_numpy(), fmt=formats, delimiter=",")


def generate_subject(
    out_dir: str | Path,
    seed: int,
    cfg: GeneratorConfig | None = None,
    movements: tuple[str, ...] = MOVEMENTS,
    name: str | None = None,
) -> SubjectSpec:
    """Write a complete virtual subject (subject.yaml, <movement>_<take>.csv and .truth.csv) to
    ``out_dir``, replacing it atomically. Returns the spec that was written."""
    cfg = cfg or GeneratorConfig()
    out_dir = Path(out_dir)
    rng = np.random.default_rng(seed)
    errors = draw_sensor_errors(cfg.sensors, cfg.noise, rng)
    heading = rng.uniform(0, 2 * np.pi)
    pose, overrides = draw_calibration_pose(rng)
    spec = subject_spec(name or out_dir.name, cfg, seed, pose, overrides)
    envelopes = []
    with atomic_dir(out_dir) as tmp:
        write_subject(spec, tmp / "subject.yaml")
        for movement in movements:
            for take in range(1, cfg.takes + 1):
                rest = pose_vector(movement, pose, overrides)
                rec = simulate_recording(movement, cfg, errors, heading + rng.normal(0, 0.2), rng, rest)
                data, truth = recording_tables(rec, cfg)
                write_recording_csv(data, tmp / f"{movement}_{take}.csv")
                truth.to_csv(tmp / f"{movement}_{take}.truth.csv", index=False, float_format="%.4f")
                if rec.tremor_envelope is not None:
                    envelopes.append(rec.tremor_envelope[rec.tremor_on])
        if cfg.tremor is not None:
            (tmp / TREMOR_TRUTH_FILE).write_text(tremor_truth_yaml(cfg.tremor, np.concatenate(envelopes), seed))
        fix_file_modes(tmp)
    return dataclasses.replace(spec, directory=out_dir)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Generate a virtual subject's raw recordings (seeded).")
    p.add_argument("--out", type=Path, required=True, help="output directory, e.g. raw/virtual_01")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rate", type=float, default=GeneratorConfig.sample_rate_hz, help="sample rate, Hz")
    p.add_argument("--takes", type=int, default=GeneratorConfig.takes)
    p.add_argument("--no-mag", action="store_true", help="omit the magnetometer columns")
    p.add_argument("--tremor", action="store_true", help="add the default VirtualTremor (SFE and EFE, 5.2 Hz)")
    args = p.parse_args(argv)
    cfg = GeneratorConfig(sample_rate_hz=args.rate, takes=args.takes, with_mag=not args.no_mag,
                          tremor=VirtualTremor() if args.tremor else None)  # fmt: skip
    spec = generate_subject(args.out, args.seed, cfg)
    n = len(list(Path(args.out).glob("*.truth.csv")))
    print(f"wrote {n} recordings of virtual subject '{spec.name}' to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
