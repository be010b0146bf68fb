"""Readers of recording files: one file in, its samples in the file's own units out.

``read_recording(path, spec)`` reads one recording of a subject as its ``import`` description
(``pipeline.imu.formats.ImportDescription``) says: delimited text (our CSV layout, or any layout
the description maps), an Axivity ``.cwa`` file (scikit-digital-health's reader) or a TSDF
recording (the ``tsdf`` library, the format of ParaDigMa and the Personalized Parkinson Project).
Every structural problem is a DataError naming the file, the line (where the file has lines) and
the problem. Physical checks and unit conversion follow in pipeline.imu.validate / ingest.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import tsdf

from pipeline.errors import DataError
from pipeline.imu.formats import (
    DELIMITERS,
    TIME_UNITS,
    Column,
    ImportDescription,
    SensorSpec,
    SubjectSpec,
    Units,
    read_text,
)


@dataclass
class RawRecording:
    """One recording as read, before any physical check.

    ``values``: sensor id -> quantity -> [N, 3] in ``units[id]`` (sensor frame). ``labels``:
    sensor id -> quantity -> the x, y, z columns' names for messages; ``groups``: sensor id ->
    quantity -> how messages name the three together. ``time_s``: the file's clock in s, or None
    where it has none (sample i is then at i / ``rate_hz``); ``time_label`` names it in messages. ``rate_hz``: the declared rate (None:
    measured from ``time_s``), ``rate_from``: what declared it. ``first_line``: the file line of
    sample 0 (None for a binary file: messages then count samples from 1).
    """

    path: Path
    values: dict[str, dict[str, np.ndarray]]
    units: dict[str, Units]
    labels: dict[str, dict[str, tuple[str, str, str]]]
    groups: dict[str, dict[str, str]]
    time_s: np.ndarray | None
    time_label: str
    rate_hz: float | None
    rate_from: str
    first_line: int | None

    @property
    def n(self) -> int:
        return len(next(iter(next(iter(self.values.values())).values())))

    def where(self, row: int) -> str:
        """``line <n>`` (text) or ``sample <n>`` (binary, from 1) of data row ``row`` (from 0)."""
        return f"line {self.first_line + row}" if self.first_line is not None else f"sample {row + 1}"


def read_recording(path: Path, spec: SubjectSpec) -> RawRecording:
    """One recording file of ``spec`` (module docstring)."""
    layout = spec.layout
    assert layout is not None
    if layout.format == "cwa":
        return read_cwa(path, spec.sensors[0], layout)
    if layout.format == "tsdf":
        return read_tsdf(path, spec.sensors[0], layout)
    return read_delimited(path, spec.sensors, layout)


# --- delimited text ----------------------------------------------------------------------------


def _split(line: str, delimiter: str | None) -> list[str]:
    """The fields of one line (quotes as in CSV for a one-character delimiter), stripped."""
    if delimiter is None:
        return line.split()
    return [f.strip() for f in next(csv.reader([line], delimiter=delimiter, skipinitialspace=True), [""])]


def read_table(
    path: Path, layout: ImportDescription, wanted: list[Column], exact: list[str] | None = None
) -> tuple[np.ndarray, list[str], list[str], int]:
    """The columns ``wanted`` (header names or numbers from 1) of a delimited file as floats.

    Returns (values [N, len(wanted)], their labels, all lines of the file, the file line of data
    row 0). ``exact``: the header must be exactly these names (our CSV layout). DataError on a
    missing or repeated column, a line whose field count differs from the header's (or the first
    data line's), an empty line, text that is not a number, NaN or Inf."""
    lines = read_text(path).splitlines()
    delimiter = DELIMITERS[layout.delimiter]
    start = layout.skip_lines
    if len(lines) <= start or (layout.header and not lines[start].strip()):
        if start == 0:
            raise DataError(path, "empty file (no header line)" if layout.header else "empty file (no data)")
        raise DataError(path, f"only {len(lines)} line(s): expected {start} skipped line(s) (import.skip_lines), then "
                              + ("a header line and data" if layout.header else "data"))
    header: list[str] | None = None
    if layout.header:
        header = [h.strip().strip('"') for h in _split(lines[start], delimiter)]
        repeated = sorted({c for c in header if header.count(c) > 1})
        if repeated:
            raise DataError(path, f"header: column(s) {', '.join(repeated)} given more than once")
        if exact is not None:
            missing = [c for c in exact if c not in header]
            extra = [c for c in header if c not in exact]
            if missing:
                raise DataError(path, f"header: missing column(s) {', '.join(missing)}")
            if extra:
                raise DataError(path, f"header: unexpected column(s) {', '.join(extra)} (not declared in subject.yaml)")
        start += 1
    first = start + 1  # file line (from 1) of data row 0
    data = lines[start:]
    if not data:
        raise DataError(path, "no data rows")
    n = len(header) if header is not None else len(_split(data[0], delimiter))
    for i, line in enumerate(data, start=first):
        if not line.strip():
            raise DataError(path, f"line {i}: empty line")
        count = len(_split(line, delimiter))
        if count != n:
            kind = "truncated line" if count < n else "too many fields"
            raise DataError(path, f"line {i}: {kind} ({count} of {n} fields)")
    index, labels = [], []
    for c in wanted:
        if isinstance(c, str):
            assert header is not None
            if c not in header:
                raise DataError(path, f"header (line {first - 1}): no column '{c}' (columns: {', '.join(header)})")
            index.append(header.index(c))
            labels.append(c)
        else:
            if c > n:
                raise DataError(path, f"line {first}: no column {c} (the lines have {n} fields)")
            index.append(c - 1)
            labels.append(header[c - 1] if header is not None else str(c))
    df = pd.read_csv(
        io.StringIO("\n".join(data)), sep=delimiter if delimiter is not None else r"\s+", header=None,
        usecols=sorted(set(index)), skipinitialspace=True, decimal=layout.decimal,
    )  # fmt: skip
    for col in df.columns:
        if not pd.api.types.is_numeric_dtype(df[col]):
            numeric = pd.to_numeric(df[col], errors="coerce")
            bad = numeric.isna() & df[col].notna()
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise DataError(path, f"line {first + row}, column {labels[index.index(col)]}: not a number {df[col].iloc[row]!r}")
    values = df[index].to_numpy(dtype=float)
    bad_rows, bad_cols = np.nonzero(~np.isfinite(values))
    if bad_rows.size:
        r, c = int(bad_rows[0]), int(bad_cols[0])
        what = "NaN (empty or 'nan')" if np.isnan(values[r, c]) else f"{values[r, c]} (infinite)"
        raise DataError(path, f"line {first + r}, column {labels[c]}: {what}; {bad_rows.size} non-finite value(s) in all")
    return values, labels, lines, first


def _rate_on_line(path: Path, lines: list[str], layout: ImportDescription) -> float:
    """The sample rate (Hz) that line ``layout.rate.line`` holds (group 1 of its ``pattern``)."""
    spec = layout.rate
    assert spec.line is not None
    text = lines[spec.line - 1].strip()
    found = text
    if spec.pattern is not None:
        m = re.search(spec.pattern, text)
        found = m.group(1) if m else ""
    try:
        rate = float(found.replace(layout.decimal, ".") if layout.decimal != "." else found)
    except ValueError:
        rate = float("nan")
    if not np.isfinite(rate) or rate <= 0:
        shown = f" (pattern {spec.pattern!r})" if spec.pattern else ""
        raise DataError(path, f"line {spec.line}: expected the sample rate in Hz{shown}, got {text!r} (import.rate)")
    return rate


def read_delimited(path: Path, sensors: tuple[SensorSpec, ...], layout: ImportDescription) -> RawRecording:
    """A delimited text recording: our CSV layout, or any layout an import description maps."""
    wanted: list[Column] = [] if layout.time is None or not layout.time.is_clock else [layout.time.column]
    for s in sensors:
        for q in s.quantities:
            wanted += list(layout.columns[s.id][q])
    exact = [str(c) for c in ([layout.time.column] if layout.time else [])] + [c for s in sensors for c in s.csv_columns()]
    values, labels, lines, first = read_table(path, layout, wanted, exact if layout.exact_header else None)
    k = 0
    time_s, time_label = None, "column time"
    if layout.time is not None and layout.time.is_clock:
        time_s = values[:, 0] * TIME_UNITS[layout.time.unit]  # type: ignore[operator]
        time_label, k = f"column {labels[0]}", 1
    out: dict[str, dict[str, np.ndarray]] = {}
    names: dict[str, dict[str, tuple[str, str, str]]] = {}
    groups: dict[str, dict[str, str]] = {}
    for s in sensors:
        out[s.id], names[s.id], groups[s.id] = {}, {}, {}
        for q in s.quantities:
            out[s.id][q] = values[:, k : k + 3]
            names[s.id][q] = tuple(labels[k : k + 3])  # type: ignore[assignment]
            groups[s.id][q] = f"{s.id}_{q}_*" if layout.exact_header else f"{', '.join(labels[k : k + 3])} ({s.id} {q})"
            k += 3
    rate, rate_from = None, "the time column"
    if layout.rate.source == "hz":
        rate = layout.rate.hz
        rate_from = f"sample_rate_hz {rate:g} Hz in subject.yaml" if layout.exact_header else f"import.rate.hz {rate:g} Hz in subject.yaml"
    elif layout.rate.source == "line":
        rate = _rate_on_line(path, lines, layout)
        rate_from = f"the rate {rate:g} Hz on line {layout.rate.line}"
    return RawRecording(path, out, {s.id: s.units for s in sensors}, names, groups, time_s, time_label, rate, rate_from, first)


# --- native formats ------------------------------------------------------------------------------


def _native(path: Path, sensor: SensorSpec, layout: ImportDescription, acc: np.ndarray, gyr: np.ndarray,
            units: Units, labels: dict[str, tuple[str, str, str]], time_s: np.ndarray,
            file_rate: float | None) -> RawRecording:
    """A RawRecording of one device's acc and gyr as a native reader found them."""
    rate, rate_from = file_rate, f"the file's sample rate {file_rate:g} Hz" if file_rate else "the time channel"
    if layout.rate.source == "hz":
        rate, rate_from = layout.rate.hz, f"import.rate.hz {layout.rate.hz:g} Hz in subject.yaml"
    elif layout.rate.source == "time":
        rate, rate_from = None, "the time channel"
    for q, v in (("time", np.asarray(time_s, dtype=float)[:, None]), ("acc", acc), ("gyr", gyr)):
        bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
        if bad.size:
            raise DataError(path, f"sample {bad[0] + 1}, {q}: not a finite number; {bad.size} sample(s) in all")
    return RawRecording(
        path, {sensor.id: {"acc": acc, "gyr": gyr}}, {sensor.id: units}, {sensor.id: labels},
        {sensor.id: {q: ", ".join(labels[q]) for q in labels}}, np.asarray(time_s, dtype=float), "time channel", rate, rate_from, None,
    )  # fmt: skip


CWA_BLOCK = 512  # bytes per data block ("AX") of a .cwa file, after its header ("MD")


def check_cwa_blocks(path: Path) -> None:
    """The block structure of a ``.cwa`` file: a header packet ``MD`` (its length in bytes 2-3,
    little-endian, plus 4), then whole 512-byte data blocks each starting with ``AX``. The reader
    (compiled Fortran) ends the process on a truncated file instead of raising, so this is
    checked first."""
    data = path.read_bytes()
    if len(data) < 4 or data[:2] != b"MD":
        raise DataError(path, "not a .cwa file (no 'MD' header packet at byte 0)")
    start = int.from_bytes(data[2:4], "little") + 4
    if start < 4 or start > len(data):
        raise DataError(path, f"not a .cwa file: header packet of {start} bytes in a file of {len(data)}")
    extra = (len(data) - start) % CWA_BLOCK
    if extra:
        raise DataError(path, f"truncated .cwa file: {extra} bytes after the last whole {CWA_BLOCK}-byte block")
    if len(data) == start:
        raise DataError(path, "no data blocks in the .cwa file")
    for offset in range(start, len(data), CWA_BLOCK):
        if data[offset : offset + 2] != b"AX":
            raise DataError(path, f"damaged .cwa file: the block at byte {offset} does not start with 'AX'")


def read_cwa(path: Path, sensor: SensorSpec, layout: ImportDescription) -> RawRecording:
    """An Axivity AX3/AX6 ``.cwa`` file (scikit-digital-health's ReadCwa): acceleration in g,
    angular rate in deg/s, the device's timestamps and its configured rate."""
    from skdh.io import ReadCwa  # a heavy import, needed only for .cwa subjects

    check_cwa_blocks(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # extension case, naive local time: not ours to report
            res = ReadCwa().predict(file=str(path))
    except Exception as exc:  # the reader raises several types for a damaged file
        raise DataError(path, f"not a readable .cwa file: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    if "accel" not in res or len(res["accel"]) == 0:
        raise DataError(path, "no samples in the .cwa file")
    if "gyro" not in res:
        raise DataError(path, "no gyroscope channels (an AX3 records acceleration only): fusion needs acc and gyr")
    labels = {"acc": ("accel_x", "accel_y", "accel_z"), "gyr": ("gyro_x", "gyro_y", "gyro_z")}
    fs = float(res["fs"]) if res.get("fs") else None
    return _native(path, sensor, layout, np.asarray(res["accel"], float), np.asarray(res["gyro"], float),
                   Units(acc="g", gyr="deg/s"), labels, res["time"], fs)  # fmt: skip


#: TSDF unit strings -> our unit names.
TSDF_UNITS: dict[str, dict[str, str]] = {
    "acc": {"m/s^2": "m/s^2", "m/s/s": "m/s^2", "m/s2": "m/s^2", "g": "g", "mg": "mg"},
    "gyr": {"deg/s": "deg/s", "degrees/s": "deg/s", "rad/s": "rad/s"},
}


def _tsdf_seconds(path: Path, unit: str, raw: np.ndarray) -> np.ndarray:
    """A TSDF time channel in s: ``[time_]relative|absolute|difference_[time_]ms|s`` units
    (differences are summed, as ParaDigMa does)."""
    u = unit.lower()
    scale = 1e-3 if u.endswith("ms") else 1.0 if u.endswith("s") else None
    kind = next((k for k in ("relative", "absolute", "difference") if k in u), None)
    if scale is None or kind is None:
        raise DataError(path, f"channel time: unknown unit {unit!r} (expected e.g. relative_ms, absolute_ms, difference_ms, relative_s)")
    t = np.asarray(raw, dtype=float).reshape(-1)
    return np.cumsum(t) * scale if kind == "difference" else t * scale


def read_tsdf(path: Path, sensor: SensorSpec, layout: ImportDescription) -> RawRecording:
    """A TSDF recording: ``path`` is its ``*_meta.json``; the time channel ``time`` and the
    channels ``import.columns`` names (ParaDigMa's ``accelerometer_x`` ... ``gyroscope_z`` by
    default) come from the binary files it describes, scaled by ``scale_factors`` where given."""
    try:
        metas = tsdf.load_metadata_from_path(str(path))
    except Exception as exc:  # the library raises several types for a bad metadata file
        raise DataError(path, f"not a TSDF metadata file: {exc}") from None

    def find(channel: str):
        for m in metas.values():
            if channel in list(m.channels):
                return m
        listed = sorted({c for m in metas.values() for c in m.channels})
        raise DataError(path, f"no channel '{channel}' (channels: {', '.join(listed)})")

    loaded: dict[str, np.ndarray] = {}

    def load(m) -> np.ndarray:
        if m.file_name in loaded:
            return loaded[m.file_name]
        try:
            data = np.asarray(tsdf.load_ndarray_from_binary(m), dtype=float)
        except Exception as exc:
            raise DataError(Path(m.file_dir_path) / m.file_name, f"cannot read the binary file that {path.name} describes: {exc}") from None
        data = data.reshape(len(data), -1)
        scale = getattr(m, "scale_factors", None)
        if scale:
            if len(scale) != data.shape[1]:
                raise DataError(path, f"{m.file_name}: {len(scale)} scale_factors for {data.shape[1]} channels")
            data = data * np.asarray(scale, dtype=float)
        loaded[m.file_name] = data
        return data

    time_meta = find("time")
    t_raw = load(time_meta)[:, list(time_meta.channels).index("time")]
    time_s = _tsdf_seconds(path, str(list(time_meta.units)[list(time_meta.channels).index("time")]), t_raw)
    arrays, units = {}, {}
    for q in ("acc", "gyr"):
        cols = []
        unit_names = set()
        for channel in layout.columns[sensor.id][q]:
            m = find(str(channel))
            j = list(m.channels).index(channel)
            cols.append(load(m)[:, j])
            unit_names.add(str(list(m.units)[j]))
        known = {TSDF_UNITS[q].get(u.lower()) for u in unit_names}
        if len(known) != 1 or None in known:
            raise DataError(path, f"channels {', '.join(map(str, layout.columns[sensor.id][q]))}: units {sorted(unit_names)} "
                                  f"(expected one of {', '.join(TSDF_UNITS[q])} for all three)")
        units[q] = known.pop()
        lengths = {len(c) for c in cols} | {len(time_s)}
        if len(lengths) != 1:
            raise DataError(path, f"channels time and {', '.join(map(str, layout.columns[sensor.id][q]))} differ in length ({sorted(lengths)} rows)")
        arrays[q] = np.column_stack(cols)
    fs = getattr(time_meta, "sampling_frequency", None)
    labels = {q: tuple(map(str, layout.columns[sensor.id][q])) for q in ("acc", "gyr")}
    return _native(path, sensor, layout, arrays["acc"], arrays["gyr"], Units(acc=units["acc"], gyr=units["gyr"]),
                   labels, time_s, float(fs) if fs else None)  # type: ignore[arg-type]  # fmt: skip
