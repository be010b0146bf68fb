"""The raw recording format: ``raw/<subject>/subject.yaml`` and its recording files (docs/raw-format.md).

``subject.yaml`` describes the sensors (id, body segment, units, nominal mounting), how the
recordings were sampled, the body and, optionally, an ``import`` description of files that are not
in our CSV layout (delimited text of another layout, Axivity ``.cwa``, TSDF). In our layout each
recording is a CSV holding ``time`` (s) then, per sensor id, ``<id>_acc_x..z``, ``<id>_gyr_x..z``
and, where the sensor declares magnetometer units, ``<id>_mag_x..z``. ``load_subject(dir)`` parses
and checks the description, rejecting unknown keys, segments and units with a ConfigError that
names the file and the key.

Recording names (``parse_recording_name``): a file's stem is ``<task>`` or ``<task>_<take>``. A
task is one or more lowercase words of letters and digits, each starting with a letter, joined by
single underscores (``rest``, ``free_living``, ``shoulder_flexion``); a take is a trailing
``_<n>`` with n >= 1 and no leading zero (1 where absent). The tasks in MOVEMENTS are the four
movements, with reference trajectories and calibration at rest at their start and end; any other
task is ingested and fused but need not start at rest.

Calibration pose: ``calibration_pose`` gives the joint angles (deg, pipeline/arm.py signs; missing
joints 0) held at rest at the start and end of every movement recording, ``calibration_pose_overrides``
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
from pipeline.errors import ConfigError, DataError
from pipeline.io import write_text

SUBJECT_FILE = "subject.yaml"
TRUTH_SUFFIX = ".truth.csv"
#: Body segments a sensor may be strapped to, in the processed table's order. ``wrist``: a watch or
#: band on the distal forearm (it turns with the forearm); ``hand``: on the back of the hand (it
#: also turns with the wrist joint), so the two are different segments, not aliases.
SEGMENTS: tuple[str, ...] = ("torso", "upper_arm", "forearm", "wrist", "hand")
MOVEMENTS: tuple[str, ...] = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")
REFERENCE_SOURCES: tuple[str, ...] = ("imu", "truth")
AXES: tuple[str, ...] = ("x", "y", "z")
#: Joint columns of ``<recording>.truth.csv`` after ``time`` (degrees, pipeline/arm.py signs).
TRUTH_COLUMNS: tuple[str, ...] = ("SFE_deg", "SAA_deg", "SEIR_deg", "EFE_deg", "FPS_deg")

STANDARD_GRAVITY = 9.80665  # m/s^2 per g
#: Factor from each accepted unit to SI (acc m/s^2, gyr rad/s, mag µT).
UNIT_TO_SI: dict[str, dict[str, float]] = {
    "acc": {"m/s^2": 1.0, "g": STANDARD_GRAVITY, "mg": STANDARD_GRAVITY * 1e-3},
    "gyr": {"rad/s": 1.0, "deg/s": np.pi / 180.0},
    "mag": {"uT": 1.0, "gauss": 100.0, "nT": 1e-3},
}
QUANTITIES: tuple[str, ...] = ("acc", "gyr", "mag")

#: Recording file formats of an import description: delimited text, Axivity, TSDF.
FORMATS: tuple[str, ...] = ("csv", "cwa", "tsdf")
NATIVE_FORMATS: tuple[str, ...] = ("cwa", "tsdf")
#: File-name ending of a format's recordings where ``import.suffix`` is not given (any case).
DEFAULT_SUFFIX: dict[str, str] = {"csv": ".csv", "cwa": ".cwa", "tsdf": "_meta.json"}
#: ``import.delimiter`` names -> the separator (None: any run of spaces and tabs).
DELIMITERS: dict[str, str | None] = {"comma": ",", "semicolon": ";", "tab": "\t", "whitespace": None}
DECIMALS: tuple[str, ...] = (".", ",")
#: Seconds per unit of a time column; ``none``: the column is not a clock and is ignored.
TIME_UNITS: dict[str, float | None] = {"s": 1.0, "ms": 1e-3, "none": None}
#: Where a recording's sample rate comes from (``import.rate.from``); ``{hz: ...}`` gives it.
RATE_SOURCES: tuple[str, ...] = ("line", "time", "file")
#: TSDF channel names read where ``import.columns`` does not name them (ParaDigMa's and the
#: Personalized Parkinson Project's names).
TSDF_CHANNELS: dict[str, tuple[str, str, str]] = {
    "acc": ("accelerometer_x", "accelerometer_y", "accelerometer_z"),
    "gyr": ("gyroscope_x", "gyroscope_y", "gyroscope_z"),
    "mag": ("magnetometer_x", "magnetometer_y", "magnetometer_z"),
}

_ID_RE = re.compile(r"^[A-Za-z][A-Za-z0-9]*$")
_WORD = r"[a-z][a-z0-9]*"
_RECORDING_RE = re.compile(rf"^(?P<task>{_WORD}(?:_{_WORD})*)(?:_(?P<take>[0-9]+))?$")
NAMING_RULE = (
    "<task> or <task>_<take>: a task is lowercase words of letters and digits, each starting with a "
    "letter, joined by single underscores (e.g. rest, free_living, shoulder_flexion); a take is a "
    "trailing _<n>, n >= 1 without leading zeros"
)

#: A column of a delimited file: its header name, or its number (1 = the first column).
Column = str | int


@dataclass(frozen=True)
class Units:
    """Units of the values in the file; ``mag: None`` means the sensor has no magnetometer columns."""

    acc: str = "m/s^2"
    gyr: str = "rad/s"
    mag: str | None = None


@dataclass(frozen=True)
class SensorSpec:
    """One IMU: ``id`` prefixes its CSV columns; ``segment`` is the body segment it is strapped to.

    ``mounting_wxyz``: nominal sensor-to-segment orientation (w, x, y, z), or None if unknown.
    ``position_m``: nominal position in the segment frame (m, from the segment's proximal joint,
    torso: from the torso origin), informational. ``acc_range``/``gyr_range``: full-scale range in
    the file's units, optional; values at or beyond it count as saturated.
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

    @property
    def quantities(self) -> tuple[str, ...]:
        """The quantities the sensor records: acc, gyr and, with a magnetometer, mag."""
        return ("acc", "gyr", "mag") if self.has_mag else ("acc", "gyr")

    def csv_columns(self) -> list[str]:
        return [c for q in self.quantities for c in self.columns(q)]


@dataclass(frozen=True)
class Body:
    """Body measurements (optional, informational): m and kg."""

    height_m: float | None = None
    mass_kg: float | None = None
    upper_arm_length_m: float | None = None
    forearm_length_m: float | None = None
    side: str = "right"


@dataclass(frozen=True)
class RateSpec:
    """Where a recording's sample rate comes from: ``hz`` given; ``source`` ``line`` (the number on
    file line ``line``, 1 = the first, or group 1 of ``pattern`` searched in it), ``time`` (the
    median interval of the time column) or ``file`` (a native format's header or time channel)."""

    source: str = "hz"
    hz: float | None = None
    line: int | None = None
    pattern: str | None = None

    def as_dict(self) -> dict[str, Any]:
        if self.source == "hz":
            return {"hz": self.hz}
        return _drop_none({"from": self.source, "line": self.line, "pattern": self.pattern})


@dataclass(frozen=True)
class TimeSpec:
    """The time column of a delimited file: its name or number, and ``unit`` (s, ms, or none: the
    column is not a clock and is ignored)."""

    column: Column
    unit: str = "s"

    @property
    def is_clock(self) -> bool:
        return TIME_UNITS[self.unit] is not None


@dataclass(frozen=True)
class ImportDescription:
    """How a subject's recording files are laid out (``import`` in subject.yaml).

    ``format``: csv (delimited text), cwa (Axivity AX3/AX6) or tsdf. ``suffix``: the recordings
    are the folder's files whose name ends with it (any case; ``*.truth.csv`` excluded); the
    recording's name is the file name without it. Delimited text only: ``delimiter``,
    ``skip_lines`` (lines before the header, or before the data without one), ``header`` (a line
    of column names follows), ``decimal``, ``time`` (None: the file has no clock; sample i is at
    i / rate). ``columns``: sensor id -> quantity -> its x, y, z source columns (delimited text:
    header names or numbers from 1; TSDF: channel names). ``rate``: where the sample rate comes
    from. ``exact_header``: our own CSV layout, whose header must be exactly the declared columns
    (not a YAML key: set where ``import`` is absent).
    """

    format: str = "csv"
    suffix: str = ".csv"
    delimiter: str = "comma"
    skip_lines: int = 0
    header: bool = True
    decimal: str = "."
    time: TimeSpec | None = None
    rate: RateSpec = field(default_factory=lambda: RateSpec("time"))
    columns: dict[str, dict[str, tuple[Column, Column, Column]]] = field(default_factory=dict)
    exact_header: bool = False

    @property
    def native(self) -> bool:
        return self.format in NATIVE_FORMATS

    def as_dict(self) -> dict[str, Any]:
        """The ``import`` mapping of subject.yaml (inverse of parsing it)."""
        out: dict[str, Any] = {"format": self.format}
        if self.suffix != DEFAULT_SUFFIX[self.format]:
            out["suffix"] = self.suffix
        if self.format == "csv":
            out.update(delimiter=self.delimiter, skip_lines=self.skip_lines, header=self.header, decimal=self.decimal)
            if self.time is not None:
                out["time"] = {"column": self.time.column, "unit": self.time.unit}
        out["rate"] = self.rate.as_dict()
        if self.columns:
            out["columns"] = {sid: {q: list(c) for q, c in qs.items()} for sid, qs in self.columns.items()}
        return out


def our_layout(sensors: tuple[SensorSpec, ...], rate: RateSpec) -> ImportDescription:
    """Our CSV layout as an import description: a header of exactly ``time`` and every sensor's
    ``<id>_<quantity>_<axis>`` columns, ``time`` in s."""
    columns = {s.id: {q: tuple(s.columns(q)) for q in s.quantities} for s in sensors}
    return ImportDescription(time=TimeSpec("time", "s"), rate=rate, columns=columns, exact_header=True)  # type: ignore[arg-type]


@dataclass(frozen=True)
class SubjectSpec:
    """A subject: where its recordings are, how they were sampled and what the sensors are.

    ``sample_rate_hz``: the nominal rate of every recording where one is declared (subject.yaml's
    ``sample_rate_hz`` or ``import.rate.hz``), else None (each recording's own rate). ``layout``:
    how the recording files are read (our CSV layout where subject.yaml has no ``import``).
    """

    name: str
    sample_rate_hz: float | None
    sensors: tuple[SensorSpec, ...]
    body: Body = field(default_factory=Body)
    reference_source: str = "imu"
    description: str = ""
    directory: Path | None = None
    #: Pose held in the static windows, joint -> deg (only the declared joints; missing ones are 0).
    calibration_pose: dict[str, float] = field(default_factory=dict)
    #: Per movement, joint -> deg replacing ``calibration_pose``'s value for that movement.
    calibration_pose_overrides: dict[str, dict[str, float]] = field(default_factory=dict)
    layout: ImportDescription | None = None

    def __post_init__(self) -> None:
        if self.layout is None:
            rate = RateSpec("hz", self.sample_rate_hz) if self.sample_rate_hz else RateSpec("time")
            object.__setattr__(self, "layout", our_layout(self.sensors, rate))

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
        """The exact header every recording CSV of this subject must have in our layout."""
        cols = ["time"]
        for s in self.sensors:
            cols += s.csv_columns()
        return cols

    def recordings(self) -> list[Path]:
        """The recording files in the subject's directory (``*.truth.csv`` excluded), sorted."""
        if self.directory is None:
            return []
        suffix = self.layout.suffix.lower()  # type: ignore[union-attr]
        return sorted(
            p for p in self.directory.iterdir()
            if p.is_file() and p.name.lower().endswith(suffix) and len(p.name) > len(suffix)
            and not p.name.lower().endswith(TRUTH_SUFFIX)
        )  # fmt: skip

    def recording_name(self, path: Path) -> str:
        """The recording's name: its file name without the layout's suffix."""
        return path.name[: -len(self.layout.suffix)]  # type: ignore[union-attr]

    def to_yaml_dict(self) -> dict[str, Any]:
        """The subject.yaml content (inverse of ``load_subject``)."""
        native = self.layout is not None and self.layout.native
        sensors = []
        for s in self.sensors:
            d: dict[str, Any] = {"id": s.id, "segment": s.segment}
            if not native:
                d["units"] = _drop_none(dataclasses.asdict(s.units))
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
        if self.layout is not None and not self.layout.exact_header:
            out["import"] = self.layout.as_dict()
        elif self.sample_rate_hz is not None:
            out["sample_rate_hz"] = float(self.sample_rate_hz)
        out.update(reference_source=self.reference_source, body=_drop_none(dataclasses.asdict(self.body)))
        if self.calibration_pose:
            out["calibration_pose"] = {j: float(v) for j, v in self.calibration_pose.items()}
        if self.calibration_pose_overrides:
            out["calibration_pose_overrides"] = {
                m: {j: float(v) for j, v in p.items()} for m, p in self.calibration_pose_overrides.items()
            }
        out["sensors"] = sensors
        return out


def parse_recording_name(stem: str, source: str | Path) -> tuple[str, int]:
    """(task, take) of a recording name such as ``shoulder_flexion_2``, ``rest`` (take 1) or
    ``free_living_3`` (module docstring); ConfigError naming ``source`` for a name that is neither
    ``<task>`` nor ``<task>_<take>``."""
    m = _RECORDING_RE.match(stem)
    if not m:
        raise ConfigError(source, f"recording name '{stem}' is not {NAMING_RULE}")
    take = m["take"]
    if take is not None and (take.startswith("0") or int(take) < 1):
        raise ConfigError(source, f"recording name '{stem}': take '{take}' is not an integer >= 1 without leading zeros")
    return m["task"], 1 if take is None else int(take)


def is_movement(task: str) -> bool:
    """Whether ``task`` is one of the four movements (reference trajectories, rest at both ends)."""
    return task in MOVEMENTS


def read_text(path: str | Path) -> str:
    """A text file's content: UTF-8 with or without a byte-order mark, any line ends (CRLF, CR
    and LF all read as line ends); DataError naming the file where it is not UTF-8 text."""
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DataError(path, f"not UTF-8 text (byte {exc.start})") from None


def load_subject(directory: str | Path) -> SubjectSpec:
    """Parse ``<directory>/subject.yaml``; ConfigError naming the file on any problem."""
    directory = Path(directory)
    path = directory / SUBJECT_FILE
    if not path.exists():
        raise ConfigError(path, "subject description not found")
    try:
        data = yaml.safe_load(read_text(path))
    except DataError as exc:
        raise ConfigError(path, exc.problem) from None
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
         "calibration_pose", "calibration_pose_overrides", "sensors", "import"),
        source,
        "top level",
    )  # fmt: skip
    for key in ("subject", "sensors"):
        if key not in d:
            raise ConfigError(source, f"missing required key '{key}'")
    name = _string(d["subject"], source, "subject")
    rate = None if d.get("sample_rate_hz") is None else _positive(d["sample_rate_hz"], source, "sample_rate_hz")
    ref = d.get("reference_source", "imu")
    if ref not in REFERENCE_SOURCES:
        raise ConfigError(source, f"reference_source: '{ref}' is not one of {', '.join(REFERENCE_SOURCES)}")
    body = _body(d.get("body") or {}, source)
    pose, overrides = _calibration_pose(d, source)
    raw_sensors = d["sensors"]
    if not isinstance(raw_sensors, list) or not raw_sensors:
        raise ConfigError(source, "sensors: expected a non-empty list")
    raw_import = d.get("import")
    fmt = _mapping(raw_import, source, "import").get("format", "csv") if raw_import is not None else "csv"
    native = fmt in NATIVE_FORMATS
    sensors = tuple(_sensor(s, source, f"sensors[{i}]", native) for i, s in enumerate(raw_sensors))
    for key in ("id", "segment"):
        values = [getattr(s, key) for s in sensors]
        dup = sorted({v for v in values if values.count(v) > 1})
        if dup:
            raise ConfigError(source, f"sensors: {key} {', '.join(dup)} given more than once (one sensor per {key})")
    layout = None
    if raw_import is not None:
        if rate is not None:
            raise ConfigError(source, "sample_rate_hz: give the rate once, as import.rate (e.g. {hz: 100}), where there is an import description")
        layout = _import(raw_import, sensors, source)
        if layout.rate.source == "hz":
            rate = layout.rate.hz
    return SubjectSpec(
        name=name,
        sample_rate_hz=rate,
        sensors=sensors,
        body=body,
        reference_source=ref,
        description=str(d.get("description", "")),
        calibration_pose=pose,
        calibration_pose_overrides=overrides,
        layout=layout,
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


def _count(value: Any, source: str | Path, where: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ConfigError(source, f"{where}: expected an integer >= {least}, got {value!r}")
    return value


def _choice(value: Any, choices: tuple[str, ...] | dict[str, Any], source: str | Path, where: str) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(source, f"{where}: {value!r} is not one of {', '.join(choices)}")
    return value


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


def _sensor(value: Any, source: str | Path, where: str, native: bool = False) -> SensorSpec:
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
    if native and d.get("units") is not None:
        raise ConfigError(source, f"{where}.units: a native format's file states its own units; leave units out")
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


_IMPORT_KEYS: dict[str, tuple[str, ...]] = {
    "csv": ("format", "suffix", "delimiter", "skip_lines", "header", "decimal", "time", "rate", "columns"),
    "cwa": ("format", "suffix", "rate"),
    "tsdf": ("format", "suffix", "rate", "columns"),
}


def _import(value: Any, sensors: tuple[SensorSpec, ...], source: str | Path) -> ImportDescription:
    """The ``import`` section: a typed ImportDescription, every key and value checked."""
    d = _mapping(value, source, "import")
    fmt = _choice(d.get("format", "csv"), FORMATS, source, "import.format")
    _known(d, _IMPORT_KEYS[fmt], source, f"import (format {fmt})")
    suffix = _string(d.get("suffix", DEFAULT_SUFFIX[fmt]), source, "import.suffix")
    if "/" in suffix or suffix.lower().endswith(TRUTH_SUFFIX):
        raise ConfigError(source, f"import.suffix: {suffix!r} must be a file-name ending such as .txt (not a path, not {TRUTH_SUFFIX})")
    if fmt in NATIVE_FORMATS and len(sensors) != 1:
        raise ConfigError(source, f"sensors: a {fmt} file holds one device: declare exactly one sensor (got {len(sensors)})")
    kw: dict[str, Any] = {"format": fmt, "suffix": suffix}
    if fmt == "csv":
        kw["delimiter"] = _choice(d.get("delimiter", "comma"), DELIMITERS, source, "import.delimiter")
        kw["skip_lines"] = _count(d.get("skip_lines", 0), source, "import.skip_lines", 0)
        header = d.get("header", True)
        if not isinstance(header, bool):
            raise ConfigError(source, f"import.header: expected true or false, got {header!r}")
        kw["header"] = header
        kw["decimal"] = _choice(d.get("decimal", "."), DECIMALS, source, "import.decimal")
        if kw["decimal"] == "," and kw["delimiter"] == "comma":
            raise ConfigError(source, "import.decimal: a decimal comma needs another delimiter (semicolon, tab or whitespace)")
        if d.get("time") is not None:
            t = _mapping(d["time"], source, "import.time")
            _known(t, ("column", "unit"), source, "import.time")
            if "column" not in t:
                raise ConfigError(source, "import.time: missing required key 'column'")
            unit = _choice(t.get("unit", "s"), TIME_UNITS, source, "import.time.unit")
            kw["time"] = TimeSpec(_column(t["column"], header, source, "import.time.column"), unit)
    rate = _rate(d.get("rate"), fmt, kw.get("time"), kw.get("skip_lines", 0), source)
    columns = _columns(d.get("columns"), fmt, sensors, kw.get("header", True), source)
    return ImportDescription(**kw, rate=rate, columns=columns)


def _column(value: Any, header: bool, source: str | Path, where: str) -> Column:
    if isinstance(value, bool) or not isinstance(value, (str, int)) or value == "":
        raise ConfigError(source, f"{where}: expected a column name or a column number (1 = the first), got {value!r}")
    if isinstance(value, int) and value < 1:
        raise ConfigError(source, f"{where}: column numbers count from 1, got {value}")
    if isinstance(value, str) and not header:
        raise ConfigError(source, f"{where}: column {value!r} by name needs a header line (import.header: true); give its number")
    return value


def _rate(value: Any, fmt: str, time: TimeSpec | None, skip_lines: int, source: str | Path) -> RateSpec:
    clock = time is not None and time.is_clock
    if value is None:
        if fmt in NATIVE_FORMATS:
            return RateSpec("file")
        if clock:
            return RateSpec("time")
        raise ConfigError(source, "import.rate: missing: give the rate ({hz: 100}), a file line that holds it ({from: line, line: 1}) or a time column ({from: time})")
    d = _mapping(value, source, "import.rate")
    if "hz" in d:
        _known(d, ("hz",), source, "import.rate")
        return RateSpec("hz", _positive(d["hz"], source, "import.rate.hz"))
    _known(d, ("from", "line", "pattern"), source, "import.rate")
    if "from" not in d:
        raise ConfigError(source, "import.rate: expected {hz: <rate>} or {from: line|time|file, ...}")
    src = _choice(d["from"], RATE_SOURCES, source, "import.rate.from")
    if src == "file" and fmt not in NATIVE_FORMATS:
        raise ConfigError(source, "import.rate.from: 'file' is for cwa and tsdf files; delimited text gives line or time")
    if src == "line" and fmt in NATIVE_FORMATS:
        raise ConfigError(source, f"import.rate.from: 'line' is for delimited text, not {fmt}")
    if src == "time" and fmt == "csv" and not clock:
        raise ConfigError(source, "import.rate.from: 'time' needs import.time with a unit of s or ms")
    if src != "line":
        if "line" in d or "pattern" in d:
            raise ConfigError(source, f"import.rate: 'line' and 'pattern' go with from: line, not from: {src}")
        return RateSpec(src)
    if "line" not in d:
        raise ConfigError(source, "import.rate: from: line needs line: <n> (1 = the first line)")
    line = _count(d["line"], source, "import.rate.line", 1)
    if line > skip_lines:
        raise ConfigError(source, f"import.rate.line: line {line} is not among the {skip_lines} skipped line(s) before the header or data (import.skip_lines)")
    pattern = d.get("pattern")
    if pattern is not None:
        try:
            if re.compile(_string(pattern, source, "import.rate.pattern")).groups != 1:
                raise ConfigError(source, f"import.rate.pattern: {pattern!r} must have exactly one group (the rate)")
        except re.error as exc:
            raise ConfigError(source, f"import.rate.pattern: not a regular expression: {exc}") from None
    return RateSpec("line", line=line, pattern=pattern)


def _columns(value: Any, fmt: str, sensors: tuple[SensorSpec, ...], header: bool, source: str | Path) -> dict[str, dict[str, tuple[Column, Column, Column]]]:
    """import.columns: sensor id -> quantity -> (x, y, z) source columns, for every declared
    sensor and exactly its quantities (TSDF: optional, channel names, ParaDigMa's by default)."""
    if fmt == "cwa":
        return {}
    if value is None:
        if fmt == "tsdf":
            return {s.id: {q: TSDF_CHANNELS[q] for q in ("acc", "gyr")} for s in sensors}
        raise ConfigError(source, "import.columns: missing: map every sensor's acc and gyr (and mag) to the file's columns")
    d = _mapping(value, source, "import.columns")
    ids = [s.id for s in sensors]
    _known(d, tuple(ids), source, "import.columns")
    out = {}
    for s in sensors:
        if s.id not in d:
            raise ConfigError(source, f"import.columns: sensor '{s.id}' has no columns")
        where = f"import.columns.{s.id}"
        qs = _mapping(d[s.id], source, where)
        wanted = ("acc", "gyr") if fmt == "tsdf" else s.quantities
        _known(qs, wanted, source, where + ("" if s.has_mag or fmt == "tsdf" else " (no units.mag declared: no magnetometer)"))
        out[s.id] = {}
        for q in wanted:
            if q not in qs:
                raise ConfigError(source, f"{where}: missing '{q}' (its x, y, z columns)")
            cols = qs[q]
            if not isinstance(cols, list) or len(cols) != 3:
                raise ConfigError(source, f"{where}.{q}: expected a list of its x, y, z columns, got {cols!r}")
            if fmt == "tsdf":
                out[s.id][q] = tuple(_string(c, source, f"{where}.{q}") for c in cols)
            else:
                out[s.id][q] = tuple(_column(c, header, source, f"{where}.{q}") for c in cols)
    return out
