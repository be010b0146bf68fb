"""Importer of the paper's eight recordings (Endrei et al. 2025, ``ref_motion_K.txt``) into the raw
format of this project (docs/raw-format.md).

Each source file holds, per 40 Hz sample: five joint angles (deg, relative to the first row: elbow y,
elbow z, shoulder x, shoulder y, shoulder z), then the accelerometer (m/s², with gravity) and the
gyro (rad/s) of an elbow-mounted IMU (forearm) and of a shoulder/upper-arm IMU. The importer writes
``<movement>_<take>.csv`` with two sensors (ids ``elbow`` -> forearm, ``shoulder`` -> upper_arm),
``<movement>_<take>.truth.csv`` with the authors' angles mapped onto SFE, SAA, SEIR, EFE, FPS, and a
``subject.yaml`` with ``reference_source: truth`` (the authors' angles are the paper's references).

Mapping of the authors' angles (inferred from the data; see docs/raw-format.md for the evidence):
  * shoulder: z = plane of elevation, y = elevation, x = axial rotation, a Z-Y-Z-like sequence
    that is singular with the arm hanging. R_TU = Rz(z) · Ry(−y) · Rz(x) (intrinsic), decomposed
    into SFE, SAA, SEIR by pipeline/arm.py. Evidence: y rises to the elevation of the upper-arm IMU
    in flexion and in abduction alike; z stays near 0 in flexion and goes to −34…−48° in abduction
    (elevation in a plane lateral of sagittal); in the elbow takes, where the upper-arm IMU tilts
    ≤ 11°, x and z swing ±50–60° in opposite directions with x + z within a few degrees of 0.
  * elbow: y = EFE (+ flexion; matches the forearm IMU's tilt), z = FPS (sign unverified: the
    IMUs show little forearm-vs-upper-arm rotation where z is large, in the abduction takes).
  * Angles are relative to the first row, so the first sample is taken as the zero pose.
  * The authors' angles lag the IMU streams by 0.9–1.7 s (cross-correlation of y with the
    upper-arm IMU's tilt); they are written as they are (they are what the paper trained on).

CLI: ``python -m pipeline.imu.endrei --src ../shared/data/endrei2025 --out raw/endrei2025``
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import savgol_filter
from scipy.spatial.transform import Rotation

from pipeline import arm
from pipeline.errors import DataError
from pipeline.imu.formats import TRUTH_COLUMNS, Body, SensorSpec, SubjectSpec, Units, write_subject
from pipeline.io import atomic_dir, fix_file_modes

SAMPLE_RATE_HZ = 40.0
N_COLUMNS = 17
#: Source file index -> recording name, as the authors' evaluation code groups them (checked
#: against the IMU data by ``movement_evidence`` and tests/imu/test_endrei_import.py).
RECORDINGS: dict[int, str] = {
    0: "shoulder_flexion_1",
    1: "shoulder_flexion_2",
    2: "shoulder_abduction_1",
    3: "shoulder_abduction_2",
    4: "elbow_flexion_1",
    5: "elbow_flexion_2",
    6: "shoulder_rotation_1",
    7: "shoulder_rotation_2",
}
ANGLES = slice(0, 5)  # elbow y, elbow z, shoulder x, shoulder y, shoulder z (deg)
SOURCE_SENSORS = {"elbow": ("forearm", slice(5, 8), slice(11, 14)), "shoulder": ("upper_arm", slice(8, 11), slice(14, 17))}


def read_source(path: Path) -> np.ndarray:
    """One ``ref_motion_K.txt`` as an [N, 17] float array; DataError naming the file otherwise."""
    try:
        data = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as exc:
        raise DataError(path, f"cannot read as whitespace-separated numbers: {exc}") from None
    if data.shape[1] != N_COLUMNS:
        raise DataError(path, f"expected {N_COLUMNS} columns, found {data.shape[1]}")
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        raise DataError(path, f"line {bad[0, 0] + 1}, column {bad[0, 1]}: not finite")
    return data


def authors_to_joint_angles(angles_deg: np.ndarray) -> np.ndarray:
    """[N, 5] authors' (elbow y, elbow z, shoulder x, shoulder y, shoulder z) -> (SFE, SAA, SEIR, EFE,
    FPS) in degrees (pipeline/arm.py convention; mapping in the module docstring)."""
    ey, ez, sx, sy, sz = np.deg2rad(angles_deg).T
    r_tu = Rotation.from_euler("ZYZ", np.column_stack([sz, -sy, sx]))
    shoulder = np.rad2deg(arm.shoulder_angles(r_tu))
    return np.column_stack([shoulder, np.rad2deg(ey), np.rad2deg(ez)])


@dataclass(frozen=True)
class MovementEvidence:
    """What the IMU streams say about a take (deg): peak tilt change of each sensor from its start,
    and the forearm's peak rotation about the vertical (gravity) direction."""

    upper_arm_tilt: float
    forearm_tilt: float
    forearm_vertical_rotation: float
    upper_arm_axis: np.ndarray  # unit vector, sensor frame: integrated gyro at the peak tilt

    def movement(self) -> str:
        if self.upper_arm_tilt > 45.0:
            return "shoulder elevation"
        if self.forearm_vertical_rotation > 45.0:
            return "shoulder_rotation"
        if self.forearm_tilt > 90.0:
            return "elbow_flexion"
        return "unclear"


def _tilt(acc: np.ndarray) -> np.ndarray:
    a = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    a0 = a[:5].mean(axis=0)
    return np.rad2deg(np.arccos(np.clip(a @ (a0 / np.linalg.norm(a0)), -1.0, 1.0)))


def movement_evidence(data: np.ndarray) -> MovementEvidence:
    """Features of one source array that tell the movements apart, from the IMU columns only."""
    fa_acc = savgol_filter(data[:, 5:8], 9, 2, axis=0)
    ua_acc = savgol_filter(data[:, 8:11], 9, 2, axis=0)
    ua_tilt, fa_tilt = _tilt(ua_acc), _tilt(fa_acc)
    fa_gyr = data[:, 11:14] - np.median(data[:20, 11:14], axis=0)
    up = fa_acc / np.linalg.norm(fa_acc, axis=1, keepdims=True)
    vertical = np.rad2deg(np.cumsum(np.sum(fa_gyr * up, axis=1)) / SAMPLE_RATE_HZ)
    ua_gyr = data[:, 14:17] - np.median(data[:20, 14:17], axis=0)
    turned = np.cumsum(ua_gyr, axis=0)[int(np.argmax(ua_tilt))]
    return MovementEvidence(
        upper_arm_tilt=float(ua_tilt.max()),
        forearm_tilt=float(fa_tilt.max()),
        forearm_vertical_rotation=float(np.abs(vertical).max()),
        upper_arm_axis=turned / max(np.linalg.norm(turned), 1e-12),
    )


def subject_spec(name: str) -> SubjectSpec:
    units = Units(acc="m/s^2", gyr="rad/s", mag=None)
    return SubjectSpec(
        name=name,
        sample_rate_hz=SAMPLE_RATE_HZ,
        sensors=(
            SensorSpec(id="shoulder", segment="upper_arm", units=units, model="shoulder/upper-arm IMU (Endrei et al. 2025)"),
            SensorSpec(id="elbow", segment="forearm", units=units, model="elbow-mounted IMU (Endrei et al. 2025)"),
        ),
        body=Body(mass_kg=81.5, upper_arm_length_m=arm.UPPER_ARM_LENGTH, forearm_length_m=arm.FOREARM_LENGTH),
        reference_source="truth",
        description=(
            "The eight reference recordings of Endrei et al. 2025 (MIT license, copyright Tamas Endrei), "
            "imported by pipeline.imu.endrei. Mountings unknown; no torso sensor. Truth = the authors' "
            "processed joint angles mapped onto this project's joints (approximate; see docs/raw-format.md)."
        ),
    )


def recording_tables(data: np.ndarray) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(recording CSV table, truth table) of one source array."""
    t = np.arange(len(data)) / SAMPLE_RATE_HZ
    cols: dict[str, np.ndarray] = {"time": t}
    for sid in ("shoulder", "elbow"):
        _, acc, gyr = SOURCE_SENSORS[sid]
        for quantity, sl in (("acc", acc), ("gyr", gyr)):
            for i, axis in enumerate("xyz"):
                cols[f"{sid}_{quantity}_{axis}"] = data[:, sl][:, i]
    q = authors_to_joint_angles(data[:, ANGLES])
    truth = pd.DataFrame({"time": t, **{c: q[:, i] for i, c in enumerate(TRUTH_COLUMNS)}})
    return pd.DataFrame(cols), truth


def import_endrei(src: str | Path, out: str | Path) -> SubjectSpec:
    """Convert ``src/ref_motion_{0..7}.txt`` into a subject directory ``out`` (replaced atomically)."""
    src, out = Path(src), Path(out)
    sources = {k: src / f"ref_motion_{k}.txt" for k in RECORDINGS}
    missing = [p.name for p in sources.values() if not p.exists()]
    if missing:
        raise DataError(src, f"missing source file(s) {', '.join(missing)}")
    spec = subject_spec(out.name)
    with atomic_dir(out) as tmp:
        write_subject(spec, tmp / "subject.yaml")
        for k, name in RECORDINGS.items():
            data, truth = recording_tables(read_source(sources[k]))
            data.to_csv(tmp / f"{name}.csv", index=False, float_format="%.6g")
            truth.to_csv(tmp / f"{name}.truth.csv", index=False, float_format="%.4f")
        fix_file_modes(tmp)
    return spec


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Import the recordings of Endrei et al. 2025 into raw/<subject>/.")
    p.add_argument("--src", type=Path, required=True, help="directory with ref_motion_0..7.txt")
    p.add_argument("--out", type=Path, required=True, help="subject directory to write, e.g. raw/endrei2025")
    args = p.parse_args(argv)
    try:
        import_endrei(args.src, args.out)
    except DataError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"imported {len(RECORDINGS)} recordings into {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
