"""Subjects as clinics record them: any subset of sensors (a single wrist sensor, 6-D or 9-D),
free-form task names, the sample rate from subject.yaml or from the file, import descriptions of
other delimited layouts, Axivity .cwa and TSDF files, spreadsheet-saved text (BOM, CRLF). Every
accepted variant gives the table our own layout gives; every refusal names the file, the line
where there is one, and the problem."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from pipeline.config import from_conf
from pipeline.errors import ConfigError, DataError
from pipeline.imu.formats import STANDARD_GRAVITY, load_subject, subject_from_dict
from pipeline.imu.ingest import IngestConfig, imu_columns, ingest_subject
from pipeline.imu.virtual_subject import GeneratorConfig, generate_subject
from pipeline.io import read_parquet_metadata
from pipeline.stages import ingest as ingest_stage
from pipeline.stages import fuse as fuse_stage
from pipeline.stages import reference as reference_stage
from tests.conftest import shared_path

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "params.yaml"
INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped
WRIST = [f"imu3_{q}_{a}" for q in ("acc", "gyr") for a in "xyz"]
MAG = [f"imu3_mag_{a}" for a in "xyz"]


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """A small generated subject (two movements, one take each, 100 Hz, three sensors)."""
    out = tmp_path_factory.mktemp("template") / "tpl"
    generate_subject(out, seed=11, cfg=GeneratorConfig(takes=1), movements=("shoulder_flexion", "elbow_flexion"))
    return out


def _frame(template: Path, rec: str = "shoulder_flexion_1", mag: bool = False) -> pd.DataFrame:
    """``time`` and the forearm sensor's (imu3) columns of a template recording."""
    return pd.read_csv(template / f"{rec}.csv")[["time", *WRIST, *(MAG if mag else [])]]


def _subject(d: Path, sensors: list[dict], **top) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / "subject.yaml").write_text(yaml.safe_dump({"subject": d.name, **top, "sensors": sensors}, sort_keys=False))
    return d


def _wrist(mag: bool = False, **extra) -> list[dict]:
    units = {"acc": "m/s^2", "gyr": "rad/s", **({"mag": "uT"} if mag else {})}
    return [{"id": "imu3", "segment": "wrist", "units": units, **extra}]


def _our_layout(tmp_path: Path, template: Path, recs: dict[str, str], mag: bool = False, **top) -> Path:
    """A wrist-only subject in our CSV layout: recording name -> template recording."""
    d = _subject(tmp_path / "ours" / "ours", _wrist(mag), **top)
    for name, src in recs.items():
        _frame(template, src, mag).to_csv(d / f"{name}.csv", index=False)
    return d


def _raises(exc_type, d: Path, *parts: str, file: str = "subject.yaml") -> str:
    with pytest.raises(exc_type) as exc:
        ingest_subject(d, INGEST)
    msg = str(exc.value)
    assert file in msg, msg
    for part in parts:
        assert part in msg, msg
    return msg


def _same_table(a: pd.DataFrame, b: pd.DataFrame, atol: float = 1e-9) -> None:
    assert list(a.columns) == list(b.columns)
    assert a[["recording", "movement", "take"]].equals(b[["recording", "movement", "take"]])
    np.testing.assert_allclose(a.drop(columns=["recording", "movement"]).to_numpy(float),
                               b.drop(columns=["recording", "movement"]).to_numpy(float), atol=atol, rtol=0)  # fmt: skip


# --- text as spreadsheets save it --------------------------------------------------------------


def _spreadsheet(path: Path) -> None:
    """Rewrite a text file as UTF-8 with a byte-order mark and CRLF line ends."""
    path.write_bytes(b"\xef\xbb\xbf" + path.read_text().replace("\n", "\r\n").encode())


def test_bom_and_crlf_are_accepted_in_recordings_truth_and_subject_yaml(tmp_path, template):
    d = tmp_path / "raw" / "tpl"
    shutil.copytree(template, d)
    plain, plain_meta = ingest_subject(d, INGEST)
    for f in [d / "subject.yaml", *d.glob("*.csv")]:
        _spreadsheet(f)
    assert (d / "shoulder_flexion_1.csv").read_bytes().startswith(b"\xef\xbb\xbftime,")
    table, meta = ingest_subject(d, INGEST)
    assert table.equals(plain) and meta == plain_meta


def test_bom_and_crlf_are_accepted_by_the_reference_stage(tmp_path, template):
    from pipeline.imu.reference import read_truth_csv, reference_source, ReferenceConfig

    f = tmp_path / "shoulder_flexion_1.truth.csv"
    shutil.copy(template / "shoulder_flexion_1.truth.csv", f)
    t, q = read_truth_csv(f)
    _spreadsheet(f)
    t2, q2 = read_truth_csv(f)
    assert np.array_equal(t, t2) and np.array_equal(q, q2)
    y = tmp_path / "subject.yaml"
    y.write_text("subject: x\nreference_source: truth\n")
    _spreadsheet(y)
    assert reference_source(from_conf(ReferenceConfig, "reference"), y) == "truth"


def test_text_that_is_not_utf8_is_refused(tmp_path, template):
    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1"})
    (d / "rest.csv").write_bytes((d / "rest.csv").read_bytes().replace(b"time", "tíme".encode("latin-1"), 1))
    _raises(DataError, d, "not UTF-8 text", file="rest.csv")


# --- sensors and tasks ---------------------------------------------------------------------------


def test_wrist_only_subject_with_free_form_tasks(tmp_path, template):
    recs = {"rest": "shoulder_flexion_1", "posture_1": "elbow_flexion_1", "drinking_2": "elbow_flexion_1",
            "free_living": "shoulder_flexion_1", "elbow_flexion_1": "elbow_flexion_1"}  # fmt: skip
    d = _our_layout(tmp_path, template, recs)
    table, meta = ingest_subject(d, INGEST)
    order = list(table.drop_duplicates("recording")["recording"])
    assert order == ["elbow_flexion_1", "drinking_2", "free_living", "posture_1", "rest"]  # movements, then tasks by name
    labels = table.drop_duplicates("recording").set_index("recording")[["movement", "take"]]
    assert labels.loc["rest"].tolist() == ["rest", 1] and labels.loc["drinking_2"].tolist() == ["drinking", 2]
    assert labels.loc["free_living"].tolist() == ["free_living", 1] and labels.loc["elbow_flexion_1"].tolist() == ["elbow_flexion", 1]
    assert list(table.columns) == ["recording", "movement", "take", "t", *imu_columns("wrist", "acc"), *imu_columns("wrist", "gyr")]
    assert meta["sensors"] == {"wrist": {"id": "imu3", "mounting_wxyz": None}} and meta["sample_rate_hz"] == 100.0
    rest = table[table["recording"] == "rest"]
    np.testing.assert_allclose(rest["wrist_gyr_z"], _frame(template)["imu3_gyr_z"], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "segments",
    [("torso",), ("upper_arm",), ("forearm",), ("wrist",), ("hand",), ("forearm", "hand"), ("torso", "wrist"),
     ("torso", "upper_arm", "forearm", "wrist")],
)
@pytest.mark.parametrize("mag", [False, True])
def test_any_subset_of_segments_with_or_without_magnetometer(tmp_path, template, segments, mag):
    """Each segment gets one of the template's three sensors' signals (the wrist and hand reuse the
    forearm's), each with its own id."""
    source = {"torso": "imu1", "upper_arm": "imu2", "forearm": "imu3", "wrist": "imu3", "hand": "imu3"}
    full = yaml.safe_load((template / "subject.yaml").read_text())["sensors"]
    units = {s["id"]: s["units"] for s in full}
    sensors, frame = [], pd.DataFrame({"time": pd.read_csv(template / "elbow_flexion_1.csv")["time"]})
    csv = pd.read_csv(template / "elbow_flexion_1.csv")
    for i, seg in enumerate(segments):
        sid, src = f"s{i}", source[seg]
        u = dict(units[src]) if mag else {k: v for k, v in units[src].items() if k != "mag"}
        sensors.append({"id": sid, "segment": seg, "units": u})
        for q in ("acc", "gyr", *(("mag",) if mag else ())):
            for a in "xyz":
                frame[f"{sid}_{q}_{a}"] = csv[f"{src}_{q}_{a}"]
    d = _subject(tmp_path / "subj", sensors, sample_rate_hz=100)
    frame.to_csv(d / "rest.csv", index=False)
    table, meta = ingest_subject(d, INGEST)
    order = [s for s in ("torso", "upper_arm", "forearm", "wrist", "hand") if s in segments]
    assert list(meta["sensors"]) == order
    qs = ("acc", "gyr", "mag") if mag else ("acc", "gyr")
    assert list(table.columns) == ["recording", "movement", "take", "t", *[c for s in order for q in qs for c in imu_columns(s, q)]]


def test_the_same_recording_twice_is_refused(tmp_path, template):
    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1", "rest_1": "shoulder_flexion_1"})
    _raises(DataError, d, "the same recording as rest.csv (task rest, take 1)", file="rest_1.csv")


def test_a_name_that_is_neither_task_nor_task_take_is_refused(tmp_path, template):
    d = _our_layout(tmp_path, template, {"Free-Living": "shoulder_flexion_1"})
    _raises(ConfigError, d, "recording name 'Free-Living' is not <task> or <task>_<take>", file="Free-Living.csv")


# --- the sample rate ---------------------------------------------------------------------------


def test_rate_from_the_time_column_of_each_recording(tmp_path, template):
    """Without a declared rate each recording's comes from its timestamps; the table takes the
    lowest (no recording is upsampled)."""
    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1"})
    _frame(template, "elbow_flexion_1").iloc[::2].to_csv(d / "posture.csv", index=False)  # 50 Hz
    table, meta = ingest_subject(d, INGEST)
    assert meta["recording_rates_hz"] == {"posture": 50.0, "rest": 100.0} and meta["sample_rate_hz"] == 50.0
    assert np.allclose(np.diff(table.loc[table["recording"] == "rest", "t"]), 0.02)
    assert ingest_subject(d, replace(INGEST, target_rate_hz=100.0))[1]["sample_rate_hz"] == 100.0


# --- import descriptions: delimited text -------------------------------------------------------


def _num(v: float, decimal: str = ".") -> str:
    return repr(float(v)).replace(".", decimal)


def test_whitespace_text_with_the_rate_on_line_1(tmp_path, template):
    """The TremorWear layout: line 1 the rate, then `t ax ay az gx gy gz` with t (ms) on a
    nominal grid that is not the clock; columns by number; CRLF and a BOM."""
    ours, _ = ingest_subject(_our_layout(tmp_path, template, {"holding_book_1": "shoulder_flexion_1"}), INGEST)
    d = _subject(tmp_path / "tw" / "tw", _wrist())
    f = _frame(template)
    lines = ["100.0"] + [" ".join([_num(2.0 * i)] + [_num(v) for v in row[1:]]) for i, row in enumerate(f.to_numpy())]
    (d / "holding_book_1.txt").write_text("\n".join(lines) + "\n")
    _spreadsheet(d / "holding_book_1.txt")
    _set_import(d, {"suffix": ".txt", "delimiter": "whitespace", "skip_lines": 1, "header": False,
                    "rate": {"from": "line", "line": 1}, "time": {"column": 1, "unit": "none"},
                    "columns": {"imu3": {"acc": [2, 3, 4], "gyr": [5, 6, 7]}}})  # fmt: skip
    table, meta = ingest_subject(d, INGEST)
    _same_table(table, ours)
    assert meta["recording_rates_hz"] == {"holding_book_1": 100.0}


def _set_import(d: Path, description: dict, **top) -> None:
    data = yaml.safe_load((d / "subject.yaml").read_text())
    data.update(top)
    data["import"] = description
    (d / "subject.yaml").write_text(yaml.safe_dump(data, sort_keys=False))


def _european(tmp_path: Path, template: Path, mag: bool = False) -> Path:
    """Semicolons, decimal commas, two lines before a header of names, time in ms, acc in mg,
    gyr in deg/s, an unmapped text column; the rate from the time column."""
    sensor = _wrist(mag)
    sensor[0]["units"].update(acc="mg", gyr="deg/s")
    d = _subject(tmp_path / "eu" / "eu", sensor)
    f = _frame(template, mag=mag)
    names = ["Zeit [ms]", "Datum", "AccX", "AccY", "AccZ", "GyrX", "GyrY", "GyrZ", *(["MagX", "MagY", "MagZ"] if mag else [])]
    rows = []
    for row in f.to_numpy():
        acc, gyr = row[1:4] / STANDARD_GRAVITY * 1000.0, np.rad2deg(row[4:7])
        rows.append(";".join([_num(row[0] * 1000.0, ","), "21.12.2026"] + [_num(v, ",") for v in (*acc, *gyr, *row[7:])]))
    (d / "drinking_1.csv").write_text("\n".join(["Gerät: Uhr 7", "Messung vom 21.12.2026", ";".join(names), *rows]) + "\n")
    _set_import(d, {"delimiter": "semicolon", "decimal": ",", "skip_lines": 2, "time": {"column": "Zeit [ms]", "unit": "ms"},
                    "rate": {"from": "time"},
                    "columns": {"imu3": {"acc": ["AccX", "AccY", "AccZ"], "gyr": ["GyrX", "GyrY", "GyrZ"],
                                         **({"mag": ["MagX", "MagY", "MagZ"]} if mag else {})}}})  # fmt: skip
    return d


@pytest.mark.parametrize("mag", [False, True])
def test_semicolons_decimal_commas_header_names_ms_mg_deg_s(tmp_path, template, mag):
    ours, _ = ingest_subject(_our_layout(tmp_path, template, {"drinking_1": "shoulder_flexion_1"}, mag=mag), INGEST)
    table, meta = ingest_subject(_european(tmp_path, template, mag), INGEST)
    _same_table(table, ours, atol=1e-9)
    assert meta["sample_rate_hz"] == 100.0


def test_tab_separated_with_the_rate_in_a_header_line_found_by_a_pattern(tmp_path, template):
    ours, _ = ingest_subject(_our_layout(tmp_path, template, {"writing": "shoulder_flexion_1"}), INGEST)
    d = _subject(tmp_path / "tab" / "tab", _wrist())
    f = _frame(template)
    body = ["\t".join(["seconds", *[c.replace("imu3_", "") for c in WRIST]])] + ["\t".join(_num(v) for v in row) for row in f.to_numpy()]
    (d / "writing.tsv").write_text("\n".join(["Device export", "Sampling rate: 100.0 Hz", *body]) + "\n")
    cols = {"acc": ["acc_x", "acc_y", "acc_z"], "gyr": ["gyr_x", "gyr_y", 7]}  # names and numbers mixed
    _set_import(d, {"suffix": ".tsv", "delimiter": "tab", "skip_lines": 2, "time": {"column": "seconds", "unit": "s"},
                    "rate": {"from": "line", "line": 2, "pattern": r"Sampling rate: ([0-9.]+) Hz"}, "columns": {"imu3": cols}})  # fmt: skip
    table, _ = ingest_subject(d, INGEST)
    _same_table(table, ours)
    (d / "writing.tsv").write_text((d / "writing.tsv").read_text().replace("Sampling rate: 100.0 Hz", "Sampling rate: 120.0 Hz"))
    _raises(DataError, d, "column seconds: measured sample rate 100.00 Hz differs from the rate 120 Hz on line 2", file="writing.tsv")


def test_import_description_round_trips_through_yaml(tmp_path, template):
    spec = load_subject(_european(tmp_path, template, mag=True))
    again = subject_from_dict(spec.to_yaml_dict(), "x")
    assert again.layout == spec.layout and again.sensors == spec.sensors and again.sample_rate_hz is None


# --- import descriptions: refusals -------------------------------------------------------------


def _valid_import() -> dict:
    return {"suffix": ".txt", "delimiter": "whitespace", "skip_lines": 1, "header": False, "rate": {"from": "line", "line": 1},
            "time": {"column": 1, "unit": "ms"}, "columns": {"imu3": {"acc": [2, 3, 4], "gyr": [5, 6, 7]}}}  # fmt: skip


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda i, t: i.update(delimter="tab"), "import (format csv): unknown key 'delimter'"),
        (lambda i, t: i.update(delimiter="pipe"), "import.delimiter: 'pipe' is not one of comma, semicolon, tab, whitespace"),
        (lambda i, t: i.update(delimiter="comma", decimal=","), "a decimal comma needs another delimiter"),
        (lambda i, t: i.update(decimal=";"), "import.decimal: ';' is not one of"),
        (lambda i, t: i.update(skip_lines=-1), "import.skip_lines: expected an integer >= 0"),
        (lambda i, t: i.update(header="yes"), "import.header: expected true or false"),
        (lambda i, t: i.update(format="xlsx"), "import.format: 'xlsx' is not one of csv, cwa, tsdf"),
        (lambda i, t: i.update(suffix=".truth.csv"), "import.suffix"),
        (lambda i, t: i["rate"].update(line=2), "import.rate.line: line 2 is not among the 1 skipped line(s)"),
        (lambda i, t: i.update(rate={"from": "time"}, time={"column": 1, "unit": "none"}), "needs import.time with a unit of s or ms"),
        (lambda i, t: (i.pop("rate"), i.pop("time")), "import.rate: missing"),
        (lambda i, t: i.update(rate={"hz": 0}), "import.rate.hz: expected a positive number"),
        (lambda i, t: i.update(rate={"hz": 100, "line": 1}), "import.rate: unknown key 'line'"),
        (lambda i, t: i.update(rate={"from": "header"}), "import.rate.from: 'header' is not one of line, time, file"),
        (lambda i, t: i.update(rate={"from": "file"}), "'file' is for cwa and tsdf files"),
        (lambda i, t: i["rate"].update(pattern="rate"), "must have exactly one group"),
        (lambda i, t: i["rate"].update(pattern="(["), "not a regular expression"),
        (lambda i, t: i["time"].update(unit="min"), "import.time.unit: 'min' is not one of s, ms, none"),
        (lambda i, t: i["time"].pop("column"), "import.time: missing required key 'column'"),
        (lambda i, t: i["time"].update(column=True), "import.time.column: expected a column name or a column number"),
        (lambda i, t: i.update(rate={"line": 1}), "import.rate: expected {hz: <rate>} or {from: line|time|file, ...}"),
        (lambda i, t: i.update(rate={"from": "line"}), "import.rate: from: line needs line: <n>"),
        (lambda i, t: i.update(rate={"from": "time", "line": 1}), "import.rate: 'line' and 'pattern' go with from: line, not from: time"),
        (lambda i, t: i.update(suffix="sub/x.txt"), "import.suffix: 'sub/x.txt' must be a file-name ending"),
        (lambda i, t: i["time"].update(zone="UTC"), "import.time: unknown key 'zone'"),
        (lambda i, t: i["time"].update(column="t"), "import.time.column: column 't' by name needs a header line"),
        (lambda i, t: i["columns"]["imu3"].update(acc=[0, 1, 2]), "import.columns.imu3.acc: column numbers count from 1"),
        (lambda i, t: i["columns"]["imu3"].update(gyr=[5, 6]), "import.columns.imu3.gyr: expected a list of its x, y, z columns"),
        (lambda i, t: i["columns"]["imu3"].update(mag=[8, 9, 10]), "import.columns.imu3 (no units.mag declared: no magnetometer): unknown key 'mag'"),
        (lambda i, t: i["columns"]["imu3"].pop("gyr"), "import.columns.imu3: missing 'gyr'"),
        (lambda i, t: i["columns"].update(imu9={}), "import.columns: unknown key 'imu9'"),
        (lambda i, t: i.update(columns={}), "import.columns: sensor 'imu3' has no columns"),
        (lambda i, t: i.pop("columns"), "import.columns: missing"),
        (lambda i, t: t.update(sample_rate_hz=100), "sample_rate_hz: give the rate once, as import.rate"),
        (lambda i, t: (i.update(format="cwa"), t["sensors"][0].pop("units")), "import (format cwa): unknown key"),
        (lambda i, t: (i.clear(), i.update(format="cwa", rate={"from": "line", "line": 1}), t["sensors"][0].pop("units")),
         "'line' is for delimited text, not cwa"),
        (lambda i, t: (i.clear(), i.update(format="cwa")), "sensors[0].units: a native format's file states its own units"),
        (lambda i, t: (i.clear(), i.update(format="tsdf"), t["sensors"][0].pop("units"), t["sensors"].append({"id": "b", "segment": "hand"})),
         "a tsdf file holds one device: declare exactly one sensor (got 2)"),
        (lambda i, t: (i.clear(), i.update(format="tsdf", columns={"imu3": {"acc": ["a", "b", "c"]}}), t["sensors"][0].pop("units")),
         "import.columns.imu3: missing 'gyr'"),
    ],
)
def test_a_bad_import_description_is_refused_naming_the_file_and_key(tmp_path, mutate, expected):
    top = {"subject": "s", "sensors": _wrist()}
    description = _valid_import()
    mutate(description, top)
    top["import"] = description
    d = tmp_path / "s"
    d.mkdir()
    (d / "subject.yaml").write_text(yaml.safe_dump(top))
    with pytest.raises(ConfigError) as exc:
        load_subject(d)
    assert str(d / "subject.yaml") in str(exc.value) and expected in str(exc.value), str(exc.value)


def _lines_of(template: Path, step_ms: float = 10.0) -> list[str]:
    """The TremorWear layout of a template recording: the rate (100 Hz), then `t ax .. gz`."""
    f = _frame(template)
    return ["100.0"] + [" ".join([_num(step_ms * i)] + [_num(v) for v in row[1:]]) for i, row in enumerate(f.to_numpy())]


def _tw_subject(tmp_path: Path, template: Path, lines: list[str] | None = None, **changes) -> Path:
    d = _subject(tmp_path / "tw" / "tw", _wrist())
    (d / "rest.txt").write_text("\n".join(lines if lines is not None else _lines_of(template)) + "\n")
    _set_import(d, {**_valid_import(), **changes})
    return d


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda ls: ls.__setitem__(0, "rate 100"), "line 1: expected the sample rate in Hz, got 'rate 100'"),
        (lambda ls: ls.__setitem__(0, "-5"), "line 1: expected the sample rate in Hz"),
        (lambda ls: ls.__setitem__(7, ls[7].rsplit(" ", 1)[0]), "line 8: truncated line (6 of 7 fields)"),
        (lambda ls: ls.__setitem__(9, ls[9] + " 1.0"), "line 10: too many fields (8 of 7 fields)"),
        (lambda ls: ls.__setitem__(12, ""), "line 13: empty line"),
        (lambda ls: ls.__setitem__(20, ls[20].replace(ls[20].split()[3], "x1", 1)), "line 21, column 4: not a number 'x1'"),
        (lambda ls: ls.__setitem__(30, ls[30].replace(ls[30].split()[5], "nan", 1)), "line 31, column 6: NaN"),
        (lambda ls: ls.__setitem__(slice(40, 42), ls[41:39:-1]), "line 42, column 1: non-monotonic"),
        (lambda ls: ls.__setitem__(41, ls[40]), "line 42, column 1: duplicate timestamp"),
        (lambda ls: ls.__delitem__(slice(2, None)), "only 1 samples"),
        (lambda ls: ls.__delitem__(slice(1, None)), "only 1 line(s): expected 1 skipped line(s) (import.skip_lines), then data"),
    ],
)
def test_bad_delimited_text_is_refused_naming_the_line(tmp_path, template, edit, expected):
    lines = _lines_of(template)
    edit(lines)
    d = _tw_subject(tmp_path, template, lines)
    _raises(DataError, d, expected, file="rest.txt")


def test_a_mapped_column_that_the_file_lacks_is_refused(tmp_path, template):
    d = _tw_subject(tmp_path, template, columns={"imu3": {"acc": [2, 3, 4], "gyr": [5, 6, 9]}})
    _raises(DataError, d, "line 2: no column 9 (the lines have 7 fields)", file="rest.txt")
    d = _european(tmp_path / "b", template)
    _set_import(d, {**yaml.safe_load((d / "subject.yaml").read_text())["import"], "time": {"column": "Time [ms]", "unit": "ms"}})
    _raises(DataError, d, "header (line 3): no column 'Time [ms]' (columns: Zeit [ms], Datum, AccX", file="drinking_1.csv")


@pytest.mark.parametrize(
    "text, expected",
    [
        ("", "empty file (no header line)"),
        ("time,imu3_acc_x,imu3_acc_y,imu3_acc_z,imu3_gyr_x,imu3_gyr_y,imu3_gyr_z\n", "no data rows"),
        ("time,imu3_acc_x,imu3_acc_x,imu3_acc_y,imu3_acc_z,imu3_gyr_x,imu3_gyr_y,imu3_gyr_z\n0,1,1,1,1,1,1,1\n",
         "header: column(s) imu3_acc_x given more than once"),
    ],
)
def test_an_empty_or_headless_recording_is_refused(tmp_path, template, text, expected):
    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1"})
    (d / "rest.csv").write_text(text)
    _raises(DataError, d, expected, file="rest.csv")


def test_a_subject_yaml_that_is_not_utf8_is_refused(tmp_path):
    d = tmp_path / "s"
    d.mkdir()
    (d / "subject.yaml").write_bytes("subject: s\ndescription: Müller\n".encode("latin-1"))
    with pytest.raises(ConfigError, match=r"subject.yaml: not UTF-8 text \(byte 25\)"):
        load_subject(d)


def test_a_folder_without_files_of_the_suffix_is_refused(tmp_path, template):
    d = _tw_subject(tmp_path, template)
    (d / "rest.txt").rename(d / "rest.dat")
    with pytest.raises(DataError, match=r"no recordings \(<task>_<take>.txt or <task>.txt\) found"):
        ingest_subject(d, INGEST)


def test_a_file_shorter_than_its_skipped_lines_is_refused(tmp_path, template):
    d = _tw_subject(tmp_path, template, ["100.0"], skip_lines=2, rate={"from": "line", "line": 1})
    _raises(DataError, d, "only 1 line(s): expected 2 skipped line(s) (import.skip_lines), then data", file="rest.txt")


def test_a_nominal_time_grid_is_checked_only_where_it_is_declared_the_clock(tmp_path, template):
    """t on a nominal 2 ms grid (500 Hz) beside a rate line of 100 Hz: accepted with unit none
    (the rate line is the clock), refused as a clock in ms."""
    lines = _lines_of(template, step_ms=2.0)
    table, meta = ingest_subject(_tw_subject(tmp_path / "a", template, lines, time={"column": 1, "unit": "none"}), INGEST)
    assert meta["sample_rate_hz"] == 100.0 and np.allclose(np.diff(table["t"]), 0.01)
    d = _tw_subject(tmp_path / "b", template, lines)
    _raises(DataError, d, "column 1: measured sample rate 500.00 Hz differs from the rate 100 Hz on line 1", file="rest.txt")


def test_stage_refusal_exits_2_writes_nothing_and_leaves_other_subjects(tmp_path, template, capsys):
    good = _tw_subject(tmp_path / "raw_a", template)
    root = tmp_path / "raw"
    shutil.copytree(good, root / "good")
    (root / "good" / "subject.yaml").write_text((root / "good" / "subject.yaml").read_text().replace("subject: tw", "subject: good"))
    out = tmp_path / "processed"
    assert ingest_stage.main(["good", "--raw", str(root), "--out", str(out), "--params", str(PARAMS)]) == 0
    before = (out / "good.parquet").read_bytes()
    bad = root / "bad"
    shutil.copytree(root / "good", bad)
    (bad / "subject.yaml").write_text((bad / "subject.yaml").read_text().replace("subject: good", "subject: bad").replace("whitespace", "spaces"))
    assert ingest_stage.main(["bad", "--raw", str(root), "--out", str(out), "--params", str(PARAMS)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and str(bad / "subject.yaml") in err and "import.delimiter: 'spaces'" in err
    assert sorted(p.name for p in out.iterdir()) == ["good.parquet"] and (out / "good.parquet").read_bytes() == before


# --- native formats: TSDF ------------------------------------------------------------------------


def _write_tsdf(d: Path, template: Path, name: str = "rest", prefix: str = "IMU_segment0001", time_unit: str = "relative_ms",
                acc_unit: str = "g", scale: bool = False, rate: float | None = 100.0) -> None:
    """ParaDigMa's TSDF layout, written with the tsdf library: ``<prefix>_time.bin`` (channel
    time) and ``<prefix>_values.bin`` (accelerometer_x..z, gyroscope_x..z), both described by one
    metadata file, here renamed ``<name>_meta.json``."""
    import tsdf

    f = _frame(template)
    t = f["time"].to_numpy() * 1000.0
    if time_unit.startswith("difference"):
        t = np.diff(t, prepend=0.0)
    acc = f[WRIST[:3]].to_numpy() / (STANDARD_GRAVITY if acc_unit == "g" else 1.0)
    gyr = np.rad2deg(f[WRIST[3:]].to_numpy())
    values = np.column_stack([acc, gyr])
    base = {"subject_id": "s1", "study_id": "tests", "device_id": "watch", "metadata_version": "0.1",
            "start_iso8601": "2026-12-21T10:00:00.000Z", "end_iso8601": "2026-12-21T10:00:08.000Z",
            **({"sampling_frequency": rate} if rate else {})}  # fmt: skip
    extra = {}
    if scale:
        factors = [1e-3] * 3 + [1e-2] * 3
        values = np.round(values / factors).astype(np.int32)
        extra["scale_factors"] = factors
    else:
        values = values.astype(np.float64)
    tm = tsdf.write_binary_file(str(d), f"{prefix}_time.bin", t.astype(np.float64), {**base, "channels": ["time"], "units": [time_unit]})
    vm = tsdf.write_binary_file(str(d), f"{prefix}_values.bin", values, {
        **base, **extra, "channels": ["accelerometer_x", "accelerometer_y", "accelerometer_z", "gyroscope_x", "gyroscope_y", "gyroscope_z"],
        "units": [acc_unit] * 3 + ["deg/s"] * 3})  # fmt: skip
    tsdf.write_metadata([tm, vm], f"{name}_meta.json")


def _tsdf_subject(tmp_path: Path) -> Path:
    return _subject(tmp_path / "ts" / "ts", [{"id": "watch", "segment": "wrist"}], **{"import": {"format": "tsdf"}})


@pytest.mark.parametrize(
    "kw, atol",
    [({}, 1e-9), ({"time_unit": "difference_ms"}, 1e-9), ({"acc_unit": "m/s^2", "rate": None}, 1e-9), ({"scale": True}, 0.01)],
)
def test_tsdf_recordings_in_paradigma_layout(tmp_path, template, kw, atol):
    ours, _ = ingest_subject(_our_layout(tmp_path, template, {"rest": "shoulder_flexion_1"}), INGEST)
    d = _tsdf_subject(tmp_path)
    _write_tsdf(d, template, **kw)
    table, meta = ingest_subject(d, INGEST)
    assert list(meta["sensors"]) == ["wrist"] and meta["recording_rates_hz"] == {"rest": 100.0}
    _same_table(table, ours, atol=atol)


@pytest.mark.parametrize(
    "kw, expected",
    [
        ({"time_unit": "ticks"}, "channel time: unknown unit 'ticks'"),
        ({"acc_unit": "furlong/s^2"}, "channels accelerometer_x, accelerometer_y, accelerometer_z: units ['furlong/s^2']"),
        ({"rate": 60.0}, "time channel: measured sample rate 100.00 Hz differs from the file's sample rate 60 Hz"),
    ],
)
def test_bad_tsdf_recordings_are_refused(tmp_path, template, kw, expected):
    d = _tsdf_subject(tmp_path)
    _write_tsdf(d, template, **kw)
    _raises(DataError, d, expected, file="rest_meta.json")


def test_tsdf_with_bad_scale_factors_or_a_non_finite_sample_is_refused(tmp_path, template):
    import json

    d = _tsdf_subject(tmp_path)
    _write_tsdf(d, template, scale=True)
    meta = json.loads((d / "rest_meta.json").read_text())
    values = next(m for m in meta["sensors"] if m["file_name"].endswith("_values.bin"))
    values["scale_factors"] = values["scale_factors"][:4]
    (d / "rest_meta.json").write_text(json.dumps(meta))
    _raises(DataError, d, "IMU_segment0001_values.bin: 4 scale_factors for 6 channels", file="rest_meta.json")
    _write_tsdf(d, template)
    raw = np.fromfile(d / "IMU_segment0001_values.bin", dtype="<f8").reshape(-1, 6)
    raw[100, 4] = np.nan
    raw.tofile(d / "IMU_segment0001_values.bin")
    _raises(DataError, d, "sample 101, gyr: not a finite number", file="rest_meta.json")


def test_tsdf_with_a_missing_channel_or_a_short_binary_is_refused(tmp_path, template):
    d = _tsdf_subject(tmp_path)
    _write_tsdf(d, template)
    _set_import(d, {"format": "tsdf", "columns": {"watch": {"acc": ["accelerometer_x", "accelerometer_y", "accelerometer_z"],
                                                             "gyr": ["gyroscope_x", "gyroscope_y", "gyro_z"]}}})  # fmt: skip
    _raises(DataError, d, "no channel 'gyro_z' (channels: accelerometer_x", file="rest_meta.json")
    _set_import(d, {"format": "tsdf"})
    values = d / "IMU_segment0001_values.bin"
    values.write_bytes(values.read_bytes()[:-48])
    _raises(DataError, d, "cannot read the binary file that rest_meta.json describes", file="IMU_segment0001_values.bin")
    (d / "rest_meta.json").write_text("{not json")
    _raises(DataError, d, "not a TSDF metadata file", file="rest_meta.json")


# --- native formats: Axivity .cwa ---------------------------------------------------------------


def _block(magic: bytes) -> bytes:
    return magic + bytes(510)


@pytest.mark.parametrize(
    "content, expected",
    [
        (b"PK\x03\x04" + bytes(1020), "not a .cwa file (no 'MD' header packet at byte 0)"),
        (b"MD\xfc\x03" + bytes(1020), "no data blocks in the .cwa file"),
        (b"MD\xfc\x03" + bytes(1020) + _block(b"AX")[:300], "truncated .cwa file: 300 bytes after the last whole 512-byte block"),
        (b"MD\xfc\x03" + bytes(1020) + _block(b"AX") + _block(b"ZZ"), "damaged .cwa file: the block at byte 1536 does not start with 'AX'"),
        (b"MD\xfc\x03" + bytes(1020) + _block(b"AX"), "not a readable .cwa file"),
    ],
)
def test_a_damaged_cwa_file_is_refused(tmp_path, content, expected):
    d = _subject(tmp_path / "ax", [{"id": "ax6", "segment": "wrist"}], **{"import": {"format": "cwa"}})
    (d / "rest.cwa").write_bytes(content)
    _raises(DataError, d, expected, file="rest.cwa")


@pytest.mark.parametrize(
    "result, expected",
    [
        ({"accel": np.zeros((0, 3)), "time": np.zeros(0), "fs": 100.0}, "no samples in the .cwa file"),
        ({"accel": np.ones((50, 3)), "time": np.arange(50) / 100.0, "fs": 100.0},
         "no gyroscope channels (an AX3 records acceleration only): fusion needs acc and gyr"),
    ],
)
def test_a_cwa_file_without_samples_or_gyroscope_is_refused(tmp_path, monkeypatch, result, expected):
    """What the reader returns for an empty AX3/AX6 file, or an AX3's (no gyroscope)."""
    import skdh.io

    monkeypatch.setattr(skdh.io.ReadCwa, "predict", lambda self, **kw: dict(result))
    d = _subject(tmp_path / "ax", [{"id": "ax3", "segment": "wrist"}], **{"import": {"format": "cwa"}})
    (d / "rest.cwa").write_bytes(b"MD\xfc\x03" + bytes(1020) + _block(b"AX"))
    _raises(DataError, d, expected, file="rest.cwa")


def _cwa_subject(tmp_path: Path) -> Path:
    d = _subject(tmp_path / "ax", [{"id": "ax6", "segment": "wrist"}], **{"import": {"format": "cwa"}})
    (d / "free_living.CWA").symlink_to(shared_path("data", "wrist", "axivity", "test_data.CWA"))
    return d


@pytest.mark.shared
def test_the_axivity_example_ingests_in_place(tmp_path):
    table, meta = ingest_subject(_cwa_subject(tmp_path), INGEST)
    assert meta["sample_rate_hz"] == 100.0 and list(meta["sensors"]) == ["wrist"]
    assert table["recording"].unique().tolist() == ["free_living"] and 360.0 < table["t"].iloc[-1] < 370.0
    acc = np.linalg.norm(table[imu_columns("wrist", "acc")].to_numpy(), axis=1)
    assert 9.0 < np.median(acc) < 10.8  # g converted to m/s^2
    assert np.percentile(np.abs(table[imu_columns("wrist", "gyr")].to_numpy()), 99) < 10.0  # deg/s converted to rad/s


# --- the shared TremorWear recordings -------------------------------------------------------------


TREMORWEAR = {"P1_holding_book.txt": "holding_book", "P2_resting.txt": "resting", "P3_writing.txt": "writing", "H1_resting.txt": "resting"}
TREMORWEAR_IMPORT = {"suffix": ".txt", "delimiter": "whitespace", "skip_lines": 1, "header": False,
                     "rate": {"from": "line", "line": 1}, "time": {"column": 1, "unit": "none"},
                     "columns": {"imu": {"acc": [2, 3, 4], "gyr": [5, 6, 7]}}}  # fmt: skip


def _tremorwear_subject(d: Path, files: list[str]) -> Path:
    _subject(d, [{"id": "imu", "segment": "wrist", "units": {"acc": "m/s^2", "gyr": "rad/s"}}])
    _set_import(d, TREMORWEAR_IMPORT)
    for k, name in enumerate(files, start=1):
        (d / f"{TREMORWEAR[name]}_{k}.txt").symlink_to(shared_path("data", "wrist", "tremorwear", name))
    return d


@pytest.mark.shared
@pytest.mark.parametrize("name", sorted(TREMORWEAR))
def test_every_tremorwear_file_ingests_in_place(tmp_path, name):
    source = shared_path("data", "wrist", "tremorwear", name)
    rate = float(source.read_text().splitlines()[0])
    table, meta = ingest_subject(_tremorwear_subject(tmp_path / "tw", [name]), INGEST)
    assert meta["sample_rate_hz"] == rate and list(meta["sensors"]) == ["wrist"]
    assert len(table) == 10_000 and np.isclose(table["t"].iloc[-1], 9_999 / rate)
    assert table["movement"].unique().tolist() == [TREMORWEAR[name]]


@pytest.mark.shared
def test_the_tremorwear_files_as_one_subject_and_fused(tmp_path):
    """Four rates (462-473 Hz) in one table: at the lowest; a single 6-D wrist sensor fuses."""
    d = _tremorwear_subject(tmp_path / "raw" / "tw", sorted(TREMORWEAR))
    table, meta = ingest_subject(d, INGEST)
    rates = meta["recording_rates_hz"]
    assert len(rates) == 4 and meta["sample_rate_hz"] == min(rates.values()) < max(rates.values())
    out = tmp_path / "processed"
    assert ingest_stage.main(["tw", "--raw", str(d.parent), "--out", str(out / "imu"), "--params", str(PARAMS)]) == 0
    assert fuse_stage.main(["tw", "--imu", str(out / "imu"), "--out", str(out / "orientation"), "--params", str(PARAMS)]) == 0
    ori = pd.read_parquet(out / "orientation" / "tw.parquet")
    q = ori[[f"wrist_q{c}" for c in "wxyz"]].to_numpy()
    assert len(ori) == len(table) and np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert read_parquet_metadata(out / "orientation" / "tw.parquet")["magnetometer"] is False


# --- downstream: fusion and the reference of subjects without arm sensors ----------------------


@pytest.mark.parametrize("mag", [False, True])
def test_a_single_wrist_sensor_fuses_6d_or_9d(tmp_path, template, mag):
    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1", "drinking": "elbow_flexion_1"}, mag=mag)
    out = tmp_path / "processed"
    assert ingest_stage.main(["ours", "--raw", str(d.parent), "--out", str(out / "imu"), "--params", str(PARAMS)]) == 0
    assert fuse_stage.main(["ours", "--imu", str(out / "imu"), "--out", str(out / "orientation"), "--params", str(PARAMS)]) == 0
    ori = pd.read_parquet(out / "orientation" / "ours.parquet")
    assert [c for c in ori.columns if c.endswith("_qw")] == ["wrist_qw"]
    assert np.allclose(np.linalg.norm(ori[[f"wrist_q{c}" for c in "wxyz"]].to_numpy(), axis=1), 1.0)
    assert read_parquet_metadata(out / "orientation" / "ours.parquet")["magnetometer"] is mag


def _through_reference(tmp_path: Path, d: Path) -> tuple[pd.DataFrame, dict]:
    out = tmp_path / "processed"
    name = d.name
    for stage, args in ((ingest_stage, ["--raw", str(d.parent), "--out", str(out / "imu")]),
                        (fuse_stage, ["--imu", str(out / "imu"), "--out", str(out / "orientation")]),
                        (reference_stage, ["--raw", str(d.parent), "--imu", str(out / "imu"), "--orientation",
                                           str(out / "orientation"), "--out", str(out / "reference")])):  # fmt: skip
        assert stage.main([name, *args, "--params", str(PARAMS)]) == 0
    path = out / "reference" / f"{name}.parquet"
    return pd.read_parquet(path), read_parquet_metadata(path)


def test_reference_of_a_wrist_only_subject_is_empty_and_says_why(tmp_path, template):
    from pipeline.imu.reference import OUTPUT_COLUMNS
    from pipeline.sim.references import load_references

    d = _our_layout(tmp_path, template, {"rest": "shoulder_flexion_1", "elbow_flexion_1": "elbow_flexion_1"})
    table, meta = _through_reference(tmp_path, d)
    assert table.empty and list(table.columns) == list(OUTPUT_COLUMNS)
    assert meta["empty_reason"] == "no arm sensors: joint angles need an upper_arm and a forearm sensor; ours has wrist"
    with pytest.raises(DataError, match=r"ours.parquet: no reference recordings \(no arm sensors.*\): this subject cannot be trained"):
        load_references(tmp_path / "processed" / "reference" / "ours.parquet")


def test_reference_of_arm_sensors_without_movements_is_empty_and_says_why(tmp_path, template):
    d = tmp_path / "raw" / "armrest"
    shutil.copytree(template, d)
    (d / "subject.yaml").write_text((d / "subject.yaml").read_text().replace("subject: tpl", "subject: armrest"))
    for f in list(d.glob("*.csv")):
        f.rename(d / f.name.replace("shoulder_flexion_1", "rest").replace("elbow_flexion_1", "posture_1"))
    table, meta = _through_reference(tmp_path, d)
    assert table.empty and meta["empty_reason"].startswith("no movement recordings")


def test_reference_from_truth_without_movement_truth_is_empty_and_says_why(tmp_path, template):
    from pipeline.imu.reference import ReferenceConfig, reference_from_truth

    shutil.copy(template / "shoulder_flexion_1.truth.csv", tmp_path / "rest.truth.csv")
    table, meta = reference_from_truth("s", tmp_path, from_conf(ReferenceConfig, "reference"))
    assert table.empty and meta["source"] == "truth" and meta["empty_reason"].startswith("no movement recordings: no *.truth.csv")


def test_joint_angles_of_a_subject_without_movement_recordings_are_refused(tmp_path, template):
    """The tremor stage's joint angles (reference.load_recordings) need movement recordings."""
    from pipeline.imu.reference import load_recordings

    imu = pd.DataFrame({"recording": "rest", "movement": "rest", "take": 1, "t": np.arange(5) / 100.0,
                        **{f"{s}_acc_{a}": 0.0 for s in ("upper_arm", "forearm") for a in "xyz"}})  # fmt: skip
    ori = imu[["recording", "movement", "take", "t"]].assign(**{f"{s}_q{c}": 1.0 if c == "w" else 0.0 for s in ("upper_arm", "forearm") for c in "wxyz"})
    with pytest.raises(DataError, match=r"imu.parquet: no recordings of the movements \(shoulder_flexion"):
        load_recordings(imu, ori, 100.0, {}, {}, "imu.parquet", "ori.parquet")
    with pytest.raises(DataError, match="imu.parquet: no arm sensors: joint angles need an upper_arm and a forearm sensor; the subject has upper_arm"):
        load_recordings(imu.drop(columns=[f"forearm_acc_{a}" for a in "xyz"]), ori, 100.0, {}, {}, "imu.parquet", "ori.parquet")


def test_reference_leaves_out_the_free_form_tasks(tmp_path, template):
    """A full arm subject with a `rest` recording beside its movements: the reference has the
    movements only, and the same angles as without it (the calibration uses the movements only)."""
    d = tmp_path / "raw" / "arm"
    shutil.copytree(template, d)
    (d / "subject.yaml").write_text((d / "subject.yaml").read_text().replace("subject: tpl", "subject: arm"))
    without, _ = _through_reference(tmp_path / "a", d)
    shutil.copy(d / "elbow_flexion_1.csv", d / "rest.csv")
    with_rest, _ = _through_reference(tmp_path / "b", d)
    assert sorted(with_rest["recording"].unique()) == ["elbow_flexion_1", "shoulder_flexion_1"]
    pd.testing.assert_frame_equal(with_rest, without)
