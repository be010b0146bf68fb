"""Ingest: the processed table follows the data contract; every kind of bad input gives an error
naming the file, the line or column and the problem, a non-zero exit, no partial output, and
leaves other subjects' outputs alone."""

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
from pipeline.imu.formats import SEGMENTS
from pipeline.imu.ingest import IngestConfig, imu_columns, ingest_subject, read_imu_table
from pipeline.imu.virtual_subject import GeneratorConfig, generate_subject
from pipeline.io import read_parquet_metadata
from pipeline.stages import ingest as stage

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "params.yaml"
REC = "shoulder_flexion_1.csv"
INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """A small generated subject (two movements, one take each, 100 Hz)."""
    out = tmp_path_factory.mktemp("template") / "subj"
    generate_subject(out, seed=11, cfg=GeneratorConfig(takes=1), movements=("shoulder_flexion", "elbow_flexion"))
    return out


@pytest.fixture
def raw(tmp_path, template) -> Path:
    """A fresh copy of the template under tmp/raw/subj; tests corrupt it."""
    d = tmp_path / "raw" / "subj"
    shutil.copytree(template, d)
    return d


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _put(path: Path, lines: list[str]) -> None:
    path.write_text("\n".join(lines) + "\n")


def _set_cell(path: Path, line: int, column: str, text: str) -> None:
    lines = _lines(path)
    header = lines[0].split(",")
    fields = lines[line - 1].split(",")
    fields[header.index(column)] = text
    lines[line - 1] = ",".join(fields)
    _put(path, lines)


def _edit_table(path: Path, fn) -> None:
    df = pd.read_csv(path)
    changed = fn(df)
    df = df if changed is None else changed
    df.to_csv(path, index=False, float_format="%.6f")


def _edit_subject(d: Path, fn) -> None:
    data = yaml.safe_load((d / "subject.yaml").read_text())
    fn(data)
    (d / "subject.yaml").write_text(yaml.safe_dump(data, sort_keys=False))


def _data_error(d: Path, *expected: str, cfg: IngestConfig = INGEST, file: str = REC) -> str:
    with pytest.raises(DataError) as exc:
        ingest_subject(d, cfg)
    msg = str(exc.value)
    assert file in msg, msg
    for part in expected:
        assert part in msg, msg
    return msg


# --- the processed table ------------------------------------------------------------------------


def test_table_follows_the_data_contract(raw):
    table, meta = ingest_subject(raw, INGEST)
    expected = ["recording", "movement", "take", "t"]
    for seg in SEGMENTS[:3]:
        for q in ("acc", "gyr", "mag"):
            expected += imu_columns(seg, q)
    assert list(table.columns) == expected
    assert table["take"].dtype == np.int64 and table["t"].dtype == np.float64
    assert set(table["recording"]) == {"shoulder_flexion_1", "elbow_flexion_1"}
    assert list(table.drop_duplicates("recording")["recording"]) == ["shoulder_flexion_1", "elbow_flexion_1"]
    assert set(meta) == {"subject", "sample_rate_hz", "sensors", "body", "reference_source", "recording_rates_hz"}
    assert meta["recording_rates_hz"] == {"shoulder_flexion_1": 100.0, "elbow_flexion_1": 100.0}
    assert meta["subject"] == "subj" and meta["sample_rate_hz"] == 100.0 and meta["reference_source"] == "imu"
    assert set(meta["sensors"]) == set(SEGMENTS[:3])
    assert meta["sensors"]["upper_arm"]["id"] == "imu2" and len(meta["sensors"]["upper_arm"]["mounting_wxyz"]) == 4
    for _, rec in table.groupby("recording"):
        t = rec["t"].to_numpy()
        assert t[0] == 0.0 and np.allclose(np.diff(t), 0.01)


def test_units_are_converted_to_si(raw):
    """The torso sensor writes g and deg/s; the table holds m/s^2 and rad/s."""
    table, _ = ingest_subject(raw, INGEST)
    csv = pd.read_csv(raw / REC)
    rec = table[table["recording"] == "shoulder_flexion_1"]
    np.testing.assert_allclose(rec["torso_acc_x"], csv["imu1_acc_x"] * 9.80665, rtol=1e-9)
    np.testing.assert_allclose(rec["torso_gyr_y"], np.deg2rad(csv["imu1_gyr_y"]), rtol=1e-9)
    np.testing.assert_allclose(rec["upper_arm_gyr_z"], csv["imu2_gyr_z"], rtol=1e-12)
    rest = np.linalg.norm(rec[imu_columns("torso", "acc")].to_numpy()[:50], axis=1)
    assert abs(rest.mean() - 9.81) < 0.1


def test_jittered_time_is_resampled_to_a_uniform_grid_from_zero(raw):
    rng = np.random.default_rng(0)

    def jitter(df):
        df["time"] = 12.5 + df["time"] + rng.uniform(-0.002, 0.002, len(df))

    _edit_table(raw / REC, jitter)
    truth = raw / "shoulder_flexion_1.truth.csv"
    _edit_table(truth, lambda df: df.__setitem__("time", df["time"] + 12.5))
    table, _ = ingest_subject(raw, INGEST)
    t = table.loc[table["recording"] == "shoulder_flexion_1", "t"].to_numpy()
    assert t[0] == 0.0 and np.allclose(np.diff(t), 0.01, atol=1e-12)


def test_target_rate_resamples(raw):
    full, _ = ingest_subject(raw, INGEST)
    half, meta = ingest_subject(raw, replace(INGEST, target_rate_hz=50.0))
    assert meta["sample_rate_hz"] == 50.0
    a = full[full["recording"] == "elbow_flexion_1"]
    b = half[half["recording"] == "elbow_flexion_1"]
    assert np.allclose(np.diff(b["t"]), 0.02)
    # Anti-aliased 50 Hz keeps the slow movement: compare with the 100 Hz samples at the same times.
    err = b["forearm_gyr_z"].to_numpy() - a["forearm_gyr_z"].to_numpy()[::2][: len(b)]
    assert np.sqrt(np.mean(err**2)) < 0.05


def test_subject_without_torso_sensor_is_accepted(raw):
    _edit_subject(raw, lambda d: d.update(sensors=[s for s in d["sensors"] if s["segment"] != "torso"]))
    for csv in raw.glob("*_[0-9].csv"):
        _edit_table(csv, lambda df: df.drop(columns=[c for c in df.columns if c.startswith("imu1_")]))
    table, meta = ingest_subject(raw, INGEST)
    assert set(meta["sensors"]) == {"upper_arm", "forearm"}
    assert not any(c.startswith("torso_") for c in table.columns)


# --- bad input: structure -----------------------------------------------------------------------


def test_missing_column(raw):
    _edit_table(raw / REC, lambda df: df.drop(columns=["imu2_gyr_x"]))
    _data_error(raw, "missing column(s) imu2_gyr_x")


def test_extra_column(raw):
    _edit_table(raw / REC, lambda df: df.insert(3, "temperature", 21.0))
    _data_error(raw, "unexpected column(s) temperature")


@pytest.mark.parametrize("text, problem", [("nan", "NaN"), ("", "NaN"), ("inf", "infinite"), ("-inf", "infinite")])
def test_nan_or_inf(raw, text, problem):
    _set_cell(raw / REC, 101, "imu3_acc_y", text)
    _data_error(raw, "line 101, column imu3_acc_y", problem)


def test_text_in_a_number_column(raw):
    _set_cell(raw / REC, 40, "imu2_gyr_z", "0.1x")
    _data_error(raw, "line 40, column imu2_gyr_z: not a number '0.1x'")


def test_truncated_line(raw):
    lines = _lines(raw / REC)
    lines[-1] = lines[-1][: len(lines[-1]) // 2]
    _put(raw / REC, lines)
    _data_error(raw, f"line {len(lines)}: truncated line")


def test_line_with_too_many_fields(raw):
    lines = _lines(raw / REC)
    lines[10] += ",1.0"
    _put(raw / REC, lines)
    _data_error(raw, "line 11: too many fields")


# --- bad input: time ----------------------------------------------------------------------------


def test_non_monotonic_timestamps(raw):
    lines = _lines(raw / REC)
    lines[50], lines[51] = lines[51], lines[50]
    _put(raw / REC, lines)
    _data_error(raw, "line 52, column time: non-monotonic")


def test_duplicate_timestamp(raw):
    _set_cell(raw / REC, 60, "time", _lines(raw / REC)[58].split(",")[0])
    _data_error(raw, "line 60, column time: duplicate timestamp")


def test_gap_longer_than_the_limit_is_rejected_and_the_limit_is_configurable(raw):
    lines = _lines(raw / REC)
    del lines[300:320]  # 0.21 s without samples
    _put(raw / REC, lines)
    _data_error(raw, "line 301, column time: gap of 0.210 s", "max_gap_s = 0.1")
    lenient = replace(INGEST, validation=replace(INGEST.validation, max_gap_s=0.5))
    table, _ = ingest_subject(raw, lenient)
    assert np.allclose(np.diff(table.loc[table["recording"] == "shoulder_flexion_1", "t"]), 0.01)


def test_declared_rate_must_match_the_timestamps(raw):
    _edit_subject(raw, lambda d: d.update(sample_rate_hz=200.0))
    _data_error(raw, "measured sample rate 100.00 Hz differs from sample_rate_hz 200 Hz")


# --- bad input: physics -------------------------------------------------------------------------


def test_saturated_sensor_flat_topped_at_a_rail(raw):
    csv = pd.read_csv(raw / REC)
    col = max((f"imu3_gyr_{a}" for a in "xyz"), key=lambda c: csv[c].abs().max())
    rail = np.round(0.8 * csv[col].abs().max(), 3)
    assert rail > 2.0, "the test needs a rail above the smallest gyro full scale"
    _edit_table(raw / REC, lambda df: df.assign(**{col: df[col].clip(-rail, rail)}))
    _data_error(raw, f"column {col}: saturated, flat-topped at", "consecutive samples")


def test_repeated_extreme_below_any_rail_is_not_saturation(raw):
    """A coarsely quantised slow peak (here: the upper-arm gyro rounded to 0.05 rad/s) repeats its
    extreme value for several samples; below the smallest full scale it is not a rail."""
    csv = pd.read_csv(raw / REC)
    coarse = csv["imu2_gyr_y"].round(1) / 2
    assert coarse.abs().max() < 2.0
    _edit_table(raw / REC, lambda df: df.assign(imu2_gyr_y=coarse))
    from pipeline.imu.validate import _longest_run

    assert _longest_run(coarse.to_numpy() == coarse.max())[0] >= 4 or _longest_run(coarse.to_numpy() == coarse.min())[0] >= 4
    ingest_subject(raw, INGEST)


def test_saturated_sensor_at_the_declared_range(raw):
    _edit_subject(raw, lambda d: d["sensors"][2].update(gyr_range=1.0))  # forearm turns faster than 1 rad/s
    _data_error(raw, "column imu3_gyr_", "saturated", "declared range ±1")


def test_acc_in_g_declared_as_m_s2(raw):
    _edit_subject(raw, lambda d: d["sensors"][0]["units"].update(acc="m/s^2"))  # torso writes g
    _data_error(raw, "columns imu1_acc_*", "acceleration magnitude at rest is 1", "values look like g")


def test_acc_in_m_s2_declared_as_g(raw):
    _edit_subject(raw, lambda d: d["sensors"][1]["units"].update(acc="g"))
    _data_error(raw, "columns imu2_acc_*", "far from 9.81", "values look like m/s^2")


def test_gyro_in_deg_s_declared_as_rad_s_fast_sensor(raw):
    """The forearm turns at up to ~200°/s: in 'rad/s' that is beyond any human arm."""
    def to_deg(df):
        for a in "xyz":
            df[f"imu3_gyr_{a}"] = np.rad2deg(df[f"imu3_gyr_{a}"])

    _edit_table(raw / REC, to_deg)
    _data_error(raw, "columns imu3_gyr_*", "exceeds the plausible", "deg/s declared as rad/s")


def test_gyro_in_deg_s_declared_as_rad_s_slow_sensor(raw):
    """The torso barely moves (|ω| of a few °/s is plausible as rad/s too): the accelerometer's
    view of gravity, which does not turn 57x faster, gives the units away."""
    _edit_subject(raw, lambda d: d["sensors"][0]["units"].update(gyr="rad/s"))  # torso writes deg/s
    msg = _data_error(raw, "columns imu1_gyr_*", "deg/s declared as rad/s")
    assert "exceeds the plausible" not in msg


def test_gyro_in_rad_s_declared_as_deg_s(raw):
    _edit_subject(raw, lambda d: d["sensors"][1]["units"].update(gyr="deg/s"))
    _data_error(raw, "columns imu2_gyr_*", "rad/s declared as deg/s")


def test_the_physical_checks_accept_every_shipped_recording():
    table, meta = ingest_subject(ROOT / "raw" / "virtual_01", INGEST)
    assert table["recording"].nunique() == 8 and meta["subject"] == "virtual_01"


# --- bad input: files and names -----------------------------------------------------------------


def test_recording_whose_name_is_neither_task_nor_task_take(raw):
    shutil.copy(raw / REC, raw / "Wrist-Flexion_1.csv")
    with pytest.raises(ConfigError, match="Wrist-Flexion_1.csv: recording name 'Wrist-Flexion_1' is not <task> or <task>_<take>"):
        ingest_subject(raw, INGEST)


def test_truth_file_without_recording(raw):
    shutil.copy(raw / "shoulder_flexion_1.truth.csv", raw / "shoulder_flexion_2.truth.csv")
    _data_error(raw, "truth file without a recording", file="shoulder_flexion_2.truth.csv")


def test_truth_required_when_it_is_the_reference_source(raw):
    _edit_subject(raw, lambda d: d.update(reference_source="truth"))
    (raw / "elbow_flexion_1.truth.csv").unlink()
    _data_error(raw, "missing: subject.yaml says reference_source: truth", file="elbow_flexion_1.truth.csv")


def test_bad_truth_file(raw):
    _edit_table(raw / "elbow_flexion_1.truth.csv", lambda df: df.drop(columns=["SEIR_deg"]))
    _data_error(raw, "missing column(s) SEIR_deg", file="elbow_flexion_1.truth.csv")


# --- the stage ----------------------------------------------------------------------------------


def _run(raw_root: Path, out: Path, subject: str, params: Path = PARAMS) -> int:
    return stage.main([subject, "--raw", str(raw_root), "--out", str(out), "--params", str(params)])


def test_stage_writes_the_table(raw, tmp_path):
    out = tmp_path / "processed"
    assert _run(raw.parent, out, "subj") == 0
    table, meta = read_imu_table(out / "subj.parquet")
    assert meta["sample_rate_hz"] == 100.0 and len(table) > 1000
    assert read_parquet_metadata(out / "subj.parquet") == meta


def test_stage_failure_exits_non_zero_leaves_no_output_and_other_subjects_intact(raw, tmp_path, capsys):
    out = tmp_path / "processed"
    shutil.copytree(raw, raw.parent / "good")
    _edit_subject(raw.parent / "good", lambda d: d.update(subject="good"))
    assert _run(raw.parent, out, "good") == 0
    good_bytes = (out / "good.parquet").read_bytes()
    _edit_table(raw / REC, lambda df: df.drop(columns=["imu2_acc_z"]))
    assert _run(raw.parent, out, "subj") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and REC in err and "imu2_acc_z" in err and err.count("\n") == 1
    assert sorted(p.name for p in out.iterdir()) == ["good.parquet"]  # no partial or temporary file
    assert (out / "good.parquet").read_bytes() == good_bytes


def test_stage_rejects_a_typo_in_the_ingest_params(raw, tmp_path, capsys):
    params = yaml.safe_load(PARAMS.read_text())
    params["ingest"]["validation"]["max_gap"] = params["ingest"]["validation"].pop("max_gap_s")
    bad = tmp_path / "params.yaml"
    bad.write_text(yaml.safe_dump(params))
    out = tmp_path / "processed"
    assert _run(raw.parent, out, "subj", bad) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "ingest.validation.max_gap" in err
    assert not out.exists() or not any(out.iterdir())
    with pytest.raises(ConfigError):
        from pipeline.config import load_typed

        load_typed(IngestConfig, "ingest", bad)


def test_stage_rejects_an_unknown_segment(raw, tmp_path, capsys):
    _edit_subject(raw, lambda d: d["sensors"][0].update(segment="scapula"))
    assert _run(raw.parent, tmp_path / "processed", "subj") == 2
    err = capsys.readouterr().err
    assert "subject.yaml" in err and "unknown segment 'scapula'" in err


def test_stage_missing_subject(tmp_path, capsys):
    assert _run(tmp_path, tmp_path / "processed", "nobody") == 2
    assert "subject directory not found" in capsys.readouterr().err


def _streams(endrei_dir=None):
    """(name, acc m/s^2, gyr rad/s, rate) of every sensor of every shipped (and Endrei) recording."""
    table, meta = ingest_subject(ROOT / "raw" / "virtual_01", INGEST)
    for rec, df in table.groupby("recording"):
        for seg in SEGMENTS[:3]:
            yield f"{rec}/{seg}", df[imu_columns(seg, "acc")].to_numpy(), df[imu_columns(seg, "gyr")].to_numpy(), 100.0
    if endrei_dir is not None:
        from pipeline.imu.endrei import read_source

        for k in range(8):
            d = read_source(endrei_dir / f"ref_motion_{k}.txt")
            yield f"ref_motion_{k}/forearm", d[:, 5:8], d[:, 11:14], 40.0
            yield f"ref_motion_{k}/upper_arm", d[:, 8:11], d[:, 14:17], 40.0


def _gyro_check(acc, gyr, rate):
    from pipeline.imu.formats import SensorSpec
    from pipeline.imu.validate import check_gyro_units

    check_gyro_units(Path("f.csv"), SensorSpec(id="s", segment="forearm"), acc, gyr, rate, INGEST.validation.gyro_units)


@pytest.mark.parametrize("with_endrei", [False, True])
def test_gyro_unit_check_separates_the_hypotheses(with_endrei, request):
    """Every real and virtual stream passes as declared and fails scaled by 180/π; scaled by π/180
    it fails wherever the gravity direction turned enough to tell (all but the torso)."""
    endrei_dir = request.getfixturevalue("endrei_dir") if with_endrei else None
    from pipeline.imu.validate import rotation_paths_deg

    cfg = INGEST.validation.gyro_units
    n = 0
    for name, acc, gyr, rate in _streams(endrei_dir):
        if with_endrei and not name.startswith("ref_motion"):
            continue
        _gyro_check(acc, gyr, rate)
        with pytest.raises(DataError, match="deg/s declared as rad/s"):
            _gyro_check(acc, np.rad2deg(gyr), rate)
        tilt, _ = rotation_paths_deg(acc, gyr, rate, cfg.lowpass_hz)
        if tilt >= cfg.min_path_deg:
            with pytest.raises(DataError, match="rad/s declared as deg/s"):
                _gyro_check(acc, np.deg2rad(gyr), rate)
            n += 1
        else:
            assert name.endswith("torso"), name
    assert n >= (16 if with_endrei else 16)


def test_truth_on_another_clock(raw):
    _edit_table(raw / "elbow_flexion_1.truth.csv", lambda df: df.assign(time=df["time"] + 5.0))
    _data_error(raw, "same clock expected", file="elbow_flexion_1.truth.csv")
