"""Synthetic arm motion for the calibration tests: true joint angles -> what the filters would give.

Not the project's virtual subject (pipeline/imu/virtual_subject.py): a minimal, exact stand-in that
lets the calibration maths be tested on its own, with perfect sensor orientations.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.arm import segment_rotations

RATE_HZ = 100.0
PEAKS_DEG = {  # movement -> peak joint angles [SFE, SAA, SEIR, EFE, FPS]
    "shoulder_flexion": [120.0, 0.0, 0.0, 10.0, 0.0],
    "shoulder_abduction": [5.0, -75.0, 0.0, 5.0, 0.0],
    "shoulder_rotation": [0.0, -10.0, 60.0, 90.0, 0.0],
    "elbow_flexion": [5.0, 0.0, 0.0, 130.0, 20.0],
}


def joint_trajectory(movement: str, duration_s: float = 6.0, static_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(t [N] s, q [N, 7] rad): static, one smooth out-and-back, static."""
    t = np.arange(0.0, duration_s, 1.0 / RATE_HZ)
    u = np.clip((t - static_s) / (duration_s - 2 * static_s), 0.0, 1.0)
    shape = np.sin(np.pi * u) ** 2
    q = np.zeros((t.size, 7))
    q[:, :5] = np.outer(shape, np.deg2rad(PEAKS_DEG[movement]))
    return t, q


def sensor_orientations(q: np.ndarray, r_gs: dict[str, Rotation], heading: dict[str, float]) -> dict[str, Rotation]:
    """R_{E_s S}(t) per segment for a torso upright facing +x, with mounting and filter heading."""
    r_tu, r_tf = segment_rotations(q)
    segs = {"torso": Rotation.identity(len(q)), "upper_arm": r_tu, "forearm": r_tf}
    return {s: Rotation.from_euler("z", heading[s]) * segs[s] * r_gs[s] for s in r_gs}


def gyro(r_es: Rotation, dt: float) -> np.ndarray:
    """Body rates in the sensor frame (rad/s) [N, 3], from consecutive orientations."""
    w = (r_es[:-1].inv() * r_es[1:]).as_rotvec() / dt
    return np.vstack([w, w[-1:]])


def up_in_sensor(r_es: Rotation) -> np.ndarray:
    """Earth up in the sensor frame, [N, 3] (what an accelerometer at rest measures, / g)."""
    return r_es.inv().apply([0.0, 0.0, 1.0])


MOVEMENTS = tuple(PEAKS_DEG)
NOMINAL = {  # segment <- sensor, as in the virtual subject: torso on the back, arm sensors lateral
    "torso": Rotation.from_matrix([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "upper_arm": Rotation.from_matrix([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]),
    "forearm": Rotation.from_matrix([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]),
}


def misaligned(rng: np.random.Generator, deg: float = 6.0, segments=("torso", "upper_arm", "forearm")) -> dict[str, Rotation]:
    """True mountings: the nominal ones turned by ``deg`` about a random axis each."""
    out = {}
    for s in segments:
        axis = rng.normal(size=3)
        out[s] = NOMINAL[s] * Rotation.from_rotvec(np.deg2rad(deg) * axis / np.linalg.norm(axis))
    return out


def subject_tables(
    rng: np.random.Generator,
    r_gs: dict[str, Rotation],
    shared_heading: bool,
    drift_deg_s: float = 0.0,
    takes: int = 1,
    drift_from: str = "start",
):
    """(imu table, orientation table, truth {recording: (t, q_deg)}) of a synthetic subject.

    Orientations are exact up to the filter's heading: one common random heading per recording
    (``shared_heading``, as with a magnetometer) or an independent one per sensor, plus a linear
    heading drift of ``drift_deg_s`` per sensor (random sign), zero at the ``start`` (a filter
    started in a known heading) or at the ``middle`` of the recording (an earth-referenced filter,
    whose heading error has no preferred end).
    """
    import pandas as pd

    imu_parts, ori_parts, truth = [], [], {}
    for movement in MOVEMENTS:
        for take in range(1, takes + 1):
            t, q = joint_trajectory(movement)
            name = f"{movement}_{take}"
            common = rng.uniform(-np.pi, np.pi)
            heading = {s: common if shared_heading else rng.uniform(-np.pi, np.pi) for s in r_gs}
            r_es = sensor_orientations(q, r_gs, heading)
            imu = pd.DataFrame({"recording": name, "movement": movement, "take": take, "t": t})
            ori = imu.copy()
            for s, r in r_es.items():
                t_zero = 0.5 * (t[0] + t[-1]) if drift_from == "middle" else t[0]
                drift = np.deg2rad(drift_deg_s) * rng.choice([-1.0, 1.0]) * (t - t_zero)
                r = Rotation.from_rotvec(np.outer(drift, [0.0, 0.0, 1.0])) * r
                w = gyro(r_es[s], 1.0 / RATE_HZ)
                f = 9.81 * up_in_sensor(r_es[s])
                for i, a in enumerate("xyz"):
                    imu[f"{s}_acc_{a}"] = f[:, i]
                    imu[f"{s}_gyr_{a}"] = w[:, i]
                quat = r.as_quat(scalar_first=True)
                for i, a in enumerate("wxyz"):
                    ori[f"{s}_q{a}"] = quat[:, i]
                for a in "xyz":
                    ori[f"{s}_bias_{a}"] = 0.0
                    ori[f"{s}_std_{a}"] = 0.001
            imu_parts.append(imu)
            ori_parts.append(ori)
            truth[name] = (t, np.rad2deg(q[:, :5]))
    return pd.concat(imu_parts, ignore_index=True), pd.concat(ori_parts, ignore_index=True), truth


def imu_metadata(subject: str, segments, nominal: bool = True) -> dict:
    return {
        "subject": subject,
        "sample_rate_hz": RATE_HZ,
        "sensors": {
            s: {"id": f"imu{i + 1}", "mounting_wxyz": list(NOMINAL[s].as_quat(scalar_first=True)) if nominal else None}
            for i, s in enumerate(segments)
        },
        "body": {},
        "reference_source": "imu",
    }
