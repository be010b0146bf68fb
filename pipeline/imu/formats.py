"""The raw recording format: ``raw/<subject>/subject.yaml`` and its CSV files (docs/raw-format.md).

``subject.yaml`` describes the sensors (id, body segment, units, nominal mounting), the sample
rate of the recordings and the body; each ``<movement>_<take>.csv`` holds ``time`` (s) then, per
sensor id, ``<id>_acc_x..z``, ``<id>_gyr_x..z`` and, where the sensor declares magnetometer units,
``<id>_mag_x..z``. ``load_subject(dir)`` parses and checks the description, rejecting unknown keys,
segments and units with a ConfigError that names the file.

Calibration pose: ``calibration_pose`` gives the joint angles (deg, pipeline/arm.py signs; missing
joints 0) held at rest at the start and end of every recording, ``calibration_pose_overrides``
changes them for one movement (e.g. shoulder_rotation starts with the elbow at 90°).

Mounting: ``mounting_wxyz`` is the unit quaternion (w, x, y, z) of the sensor frame with respect to
the segment frame (pipeline/arm.py), i.e. ``v_segment = R(mounting) · v_sensor``.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pipeline.arm import MEASURED_JOINTS
from pipeline.errors import ConfigError
from pipeline.io import write_text

SUBJECT_FILE = "subject.yaml"
SEGMENTS: tuple[str, ...] = ("torso", "upper_arm", "forearm")
MOVEMENTS: tuple[str, ...] = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")
REFERENCE_SOURCES: tuple[str, ...] = ("imu", "truth")
AXES: tuple[str, ...] = ("x", "y", "z")
#: Joint columns of ``<recording>.truth.csv`` after ``time`` (degrees, pipeline/arm.py signs).
TRUTH_COLUMNS: tuple[str, ...] = ("SFE_deg", "SAA_deg", "SEIR_deg", "EFE_deg", "FPS_deg")

STANDARD_GRAVITY = 9.80665  # m/s^2 per g
#: Factor from each accepted unit to SI (acc m/s^2, gyr rad/s, mag µT).
UNIT_TO_SI: dict[str, dict[str, float]] = {
    "acc": {"m/s^2": 1.0, "g": STANDARD_GRAVITY},
    "gyr": {"rad/s": 1.0, "deg/s": np.pi / 180.0},
    "mag": {"uT": 1.0, "gauss": 100.0, "nT": 1e-3},
}
QUANTITIES: tuple[str, ...] = ("acc", "gyr", "mag")

_ID_RE = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")
_RECORDING_RE = re.compile(r"^(?P<movement>[a-z_]+?)_(?P<take>[0-9]+)$")


@dataclass(frozen=True)
class Units:
    """Units of the values in the CSV; ``mag: None`` means the sensor has no magnetometer columns."""

    acc: str = "m/s^2"
    gyr: str = "rad/s"
    mag: str | None = None


@dataclass(frozen=True)
class SensorSpec:
    """One IMU: ``id`` prefixes its CSV columns; ``segment`` is the body segment it is strapped to.

    ``mounting_wxyz``: nominal sensor-to-segment orientation (w, x, y, z), or None if unknown.
    ``position_m``: nominal position in the segment frame (m, from the segment's proximal joint,
    torso: from the torso origin), informational. ``acc_range``/``gyr_range``: full-scale range in
    the declared units, optional; values at or beyond it count as saturated.
    """

    id: str
    segment: str
    units: Units = field(default_factory=Units)
    mounting_wxyz: tuple[float, float, float, float] | None = None
    position_m: tuple[float, float, float] | None = None
    acc_range: float | None = None
    gyr_range: float | None = None
    model: str | None = None

    def columns(self, quantity: str) -> list[str]:
        return [f"{self.id}_{quantity}_{a}" for a in AXES]

    @property
    def has_mag(self) -> bool:
        return self.units.mag is not None

    def csv_columns(self) -> list[str]:
        cols = self.columns("acc") + self.columns("gyr")
        return cols + self.columns("mag") if self.has_mag else cols


@dataclass(frozen=True)
class Body:
    """Body measurements (optional, informational): m and kg."""

    height_m: float | None = None
    mass_kg: float | None = None
    upper_arm_length_m: float | None = None
    forearm_length_m: float | None = None
    side: str = "right"


@dataclass(frozen=True)
class SubjectSpec:
    """A subject: where its recordings are, how they were sampled and what the sensors are."""

    name: str
    sample_rate_hz: float
    sensors: tuple[SensorSpec, ...]
    body: Body = field(default_factory=Body)
    reference_source: str = "imu"
    description: str = ""
    directory: Path | None = None
    #: Pose held in the static windows, joint -> deg (only the declared joints; missing ones are 0).
    calibration_pose: dict[str, float] = field(default_factory=dict)
    #: Per movement, joint -> deg replacing ``calibration_pose``'s value for that movement.
    calibration_pose_overrides: dict[str, dict[str, float]] = field(default_factory=dict)

    def pose_for(self, movement: str) -> dict[str, float]:
        """All MEASURED_JOINTS -> deg of the calibration pose of ``movement``'s recordings."""
        pose = {j: 0.0 for j in MEASURED_JOINTS}
        return {**pose, **self.calibration_pose, **self.calibration_pose_overrides.get(movement, {})}

    @property
    def segments(self) -> tuple[str, ...]:
        """Segments that carry a sensor, in the canonical order of SEGMENTS."""
        present = {s.segment for s in self.sensors}
        return tuple(s for s in SEGMENTS if s in present)

    def sensor(self, segment: str) -> SensorSpec:
        for s in self.sensors:
            if s.segment == segment:
                return s
        raise KeyError(segment)

    def csv_columns(self) -> list[str]:
        """The exact header every recording CSV of this subject must have."""
        cols = ["time"]
        for s in self.sensors:
            cols += s.csv_columns()
        return cols

    def recordings(self) -> list[Path]:
        """The recording CSVs in the subject's directory (``*.truth.csv`` excluded), sorted."""
        if self.directory is None:
            return []
        return sorted(p for p in self.directory.glob("*.csv") if not p.name.endswith(".truth.csv"))

    def to_yaml_dict(self) -> dict[str, Any]:
        """The subject.yaml content (inverse of ``load_subject``)."""
        sensors = []
        for s in self.sensors:
            d: dict[str, Any] = {"id": s.id, "segment": s.segment, "units": _drop_none(dataclasses.asdict(s.units))}
            for key in ("mounting_wxyz", "position_m"):
                val = getattr(s, key)
                if val is not None:
                    d[key] = [float(v) for v in val]
            for key in ("acc_range", "gyr_range", "model"):
                if getattr(s, key) is not None:
                    d[key] = getattr(s, key)
            sensors.append(d)
        out: dict[str, Any] = {"subject": self.name}
        if self.description:
            out["description"] = self.description
        out.update(
            sample_rate_hz=float(self.sample_rate_hz),
            reference_source=self.reference_source,
            body=_drop_none(dataclasses.asdict(self.body)),
        )
        if self.calibration_pose:
            out["calibration_pose"] = {j: float(v) for j, v in self.calibration_pose.items()}
        if self.calibration_pose_overrides:
            out["calibration_pose_overrides"] = {
                m: {j: float(v) for j, v in p.items()} for m, p in self.calibration_pose_overrides.items()
            }
        out["sensors"] = sensors
        return out


def parse_recording_name(stem: str, source: str | Path) -> tuple[str, int]:
    """(movement, take) from a file stem such as ``shoulder_flexion_2``."""
    m = _RECORDING_RE.match(stem)
    if not m or m["movement"] not in MOVEMENTS or int(m["take"]) < 1:
        raise ConfigError(
            source,
            f"recording name '{stem}' is not <movement>_<take> with movement one of "
            f"{', '.join(MOVEMENTS)} and take >= 1",
        )
    return m["movement"], int(m["take"])


def load_subject(directory: str | Path) -> SubjectSpec:
    """Parse ``<directory>/subject.yaml``; ConfigError naming the file on any problem."""
    directory = Path(directory)
    path = directory / SUBJECT_FILE
    if not path.exists():
        raise ConfigError(path, "subject description not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(path, f"not valid YAML: {str(exc).splitlines()[0]}") from None
    spec = subject_from_dict(data, path)
    if spec.name != directory.resolve().name:
        raise ConfigError(path, f"subject: '{spec.name}' differs from its directory name '{directory.resolve().name}'")
    return dataclasses.replace(spec, directory=directory)


def subject_from_dict(data: Any, source: str | Path) -> SubjectSpec:
    """Build a SubjectSpec from the parsed YAML mapping (checks as ``load_subject``)."""
    d = _mapping(data, source, "top level")
    _known(
        d,
        ("subject", "description", "sample_rate_hz", "reference_source", "body",
         "calibration_pose", "calibration_pose_overrides", "sensors"),
        source,
        "top level",
    )  # fmt: skip
    for key in ("subject", "sample_rate_hz", "sensors"):
        if key not in d:
            raise ConfigError(source, f"missing required key '{key}'")
    name = _string(d["subject"], source, "subject")
    rate = _positive(d["sample_rate_hz"], source, "sample_rate_hz")
    ref = d.get("reference_source", "imu")
    if ref not in REFERENCE_SOURCES:
        raise ConfigError(source, f"reference_source: '{ref}' is not one of {', '.join(REFERENCE_SOURCES)}")
    body = _body(d.get("body") or {}, source)
    pose, overrides = _calibration_pose(d, source)
    raw_sensors = d["sensors"]
    if not isinstance(raw_sensors, list) or not raw_sensors:
        raise ConfigError(source, "sensors: expected a non-empty list")
    sensors = tuple(_sensor(s, source, f"sensors[{i}]") for i, s in enumerate(raw_sensors))
    for key in ("id", "segment"):
        values = [getattr(s, key) for s in sensors]
        dup = sorted({v for v in values if values.count(v) > 1})
        if dup:
            raise ConfigError(source, f"sensors: {key} {', '.join(dup)} given more than once (one sensor per {key})")
    segments = {s.segment for s in sensors}
    if not {"upper_arm", "forearm"} <= segments:
        raise ConfigError(source, "sensors: an upper_arm and a forearm sensor are required (torso is optional)")
    return SubjectSpec(
        name=name,
        sample_rate_hz=rate,
        sensors=sensors,
        body=body,
        reference_source=ref,
        description=str(d.get("description", "")),
        calibration_pose=pose,
        calibration_pose_overrides=overrides,
    )


def write_subject(spec: SubjectSpec, path: str | Path) -> None:
    """Write ``spec`` as subject.yaml (atomically)."""
    write_text(yaml.safe_dump(spec.to_yaml_dict(), sort_keys=False, default_flow_style=None, width=100), path)


# --- parsing helpers ---------------------------------------------------------------------------


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


def _mapping(value: Any, source: str | Path, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(source, f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _known(d: dict[str, Any], allowed: tuple[str, ...], source: str | Path, where: str) -> None:
    unknown = [k for k in d if k not in allowed]
    if unknown:
        raise ConfigError(
            source, f"{where}: unknown key '{unknown[0]}' (allowed: {', '.join(allowed)})"
        )


def _string(value: Any, source: str | Path, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(source, f"{where}: expected a non-empty string, got {value!r}")
    return value


def _positive(value: Any, source: str | Path, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise ConfigError(source, f"{where}: expected a positive number, got {value!r}")
    return float(value)


def _vector(value: Any, n: int, source: str | Path, where: str) -> tuple[float, ...]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value)
    ):
        raise ConfigError(source, f"{where}: expected a list of {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _joint_angles(value: Any, source: str | Path, where: str) -> dict[str, float]:
    d = _mapping(value, source, where)
    out = {}
    for joint, v in d.items():
        if joint not in MEASURED_JOINTS:
            raise ConfigError(source, f"{where}: unknown joint '{joint}' (expected {', '.join(MEASURED_JOINTS)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
            raise ConfigError(source, f"{where}.{joint}: expected a finite number of degrees, got {v!r}")
        out[joint] = float(v)
    return out


def _calibration_pose(d: dict[str, Any], source: str | Path) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """(calibration_pose, calibration_pose_overrides) of the top-level mapping, both deg."""
    pose = _joint_angles(d.get("calibration_pose") or {}, source, "calibration_pose")
    raw = _mapping(d.get("calibration_pose_overrides") or {}, source, "calibration_pose_overrides")
    overrides = {}
    for movement, p in raw.items():
        if movement not in MOVEMENTS:
            raise ConfigError(
                source, f"calibration_pose_overrides: unknown movement '{movement}' (expected one of {', '.join(MOVEMENTS)})"
            )
        overrides[movement] = _joint_angles(p or {}, source, f"calibration_pose_overrides.{movement}")
    return pose, overrides


def _body(value: Any, source: str | Path) -> Body:
    d = _mapping(value, source, "body")
    fields = tuple(f.name for f in dataclasses.fields(Body))
    _known(d, fields, source, "body")
    kw: dict[str, Any] = {}
    for key, v in d.items():
        if key == "side":
            if v not in ("right", "left"):
                raise ConfigError(source, f"body.side: '{v}' is not right or left")
            kw[key] = v
        elif v is not None:
            kw[key] = _positive(v, source, f"body.{key}")
    return Body(**kw)


def _units(value: Any, source: str | Path, where: str) -> Units:
    d = _mapping(value, source, where)
    _known(d, QUANTITIES, source, where)
    kw: dict[str, Any] = {}
    for q in QUANTITIES:
        if q not in d:
            continue
        u = d[q]
        if u is None and q == "mag":
            continue
        if u not in UNIT_TO_SI[q]:
            raise ConfigError(source, f"{where}.{q}: unknown unit {u!r} (expected one of {', '.join(UNIT_TO_SI[q])})")
        kw[q] = u
    return Units(**kw)


def _sensor(value: Any, source: str | Path, where: str) -> SensorSpec:
    d = _mapping(value, source, where)
    _known(d, tuple(f.name for f in dataclasses.fields(SensorSpec)), source, where)
    for key in ("id", "segment"):
        if key not in d:
            raise ConfigError(source, f"{where}: missing required key '{key}'")
    sid = d["id"]
    if not isinstance(sid, str) or not _ID_RE.match(sid):
        raise ConfigError(source, f"{where}.id: {sid!r} must be letters and digits, starting with a letter")
    segment = d["segment"]
    if segment not in SEGMENTS:
        raise ConfigError(
            source, f"{where}.segment: unknown segment {segment!r} for sensor '{sid}' (expected one of {', '.join(SEGMENTS)})"
        )
    mounting = None
    if d.get("mounting_wxyz") is not None:
        mounting = _vector(d["mounting_wxyz"], 4, source, f"{where}.mounting_wxyz")
        norm = float(np.linalg.norm(mounting))
        if abs(norm - 1.0) > 1e-3:
            raise ConfigError(source, f"{where}.mounting_wxyz: not a unit quaternion (norm {norm:.4f})")
        mounting = tuple(v / norm for v in mounting)
    position = None
    if d.get("position_m") is not None:
        position = _vector(d["position_m"], 3, source, f"{where}.position_m")
    ranges = {
        key: _positive(d[key], source, f"{where}.{key}") for key in ("acc_range", "gyr_range") if d.get(key) is not None
    }
    return SensorSpec(
        id=sid,
        segment=segment,
        units=_units(d.get("units") or {}, source, f"{where}.units"),
        mounting_wxyz=mounting,  # type: ignore[arg-type]
        position_m=position,  # type: ignore[arg-type]
        model=None if d.get("model") is None else str(d["model"]),
        **ranges,
    )
