"""Stage reference end to end: tables in, one row per simulation step out; every bad input fails
cleanly (exit 2, one line naming file and problem, no output, other subjects untouched)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml

from . import _arm_motion as am
from pipeline.config import PARAMS_FILE, load_params
from pipeline.io import read_parquet_metadata, write_parquet
from pipeline.stages.reference import main

SUBJECT_YAML = """subject: {name}
sample_rate_hz: 100.0
reference_source: {source}
sensors:
- {{id: imu1, segment: torso}}
- {{id: imu2, segment: upper_arm}}
- {{id: imu3, segment: forearm}}
"""
ANGLES = ["SFE_deg", "SAA_deg", "SEIR_deg", "EFE_deg", "FPS_deg"]


def _params(tmp_path, **reference) -> str:
    params = load_params(PARAMS_FILE)
    params["reference"] = {**params["reference"], **reference}
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(params))
    return str(path)


@pytest.fixture()
def subject(tmp_path):
    """A synthetic subject with exact (magnetometer-aligned) orientations: (root, name, truth)."""
    name = "synth"
    rng = np.random.default_rng(11)
    imu, ori, truth = am.subject_tables(rng, am.misaligned(rng, 6.0), shared_heading=True)
    raw = tmp_path / "raw" / name
    raw.mkdir(parents=True)
    (raw / "subject.yaml").write_text(SUBJECT_YAML.format(name=name, source="imu"))
    for rec, (t, q) in truth.items():
        pd.DataFrame({"time": t, **{c: q[:, i] for i, c in enumerate(ANGLES)}}).to_csv(raw / f"{rec}.truth.csv", index=False)
    write_parquet(imu, tmp_path / "processed/imu" / f"{name}.parquet", am.imu_metadata(name, ["torso", "upper_arm", "forearm"]))
    write_parquet(ori, tmp_path / "processed/orientation" / f"{name}.parquet", {"subject": name, "sample_rate_hz": am.RATE_HZ, "magnetometer": True})
    return tmp_path, name, truth


def _run(root, name, params, capsys=None, **paths):
    args = [
        name, "--params", params, "--raw", str(root / "raw"),
        "--imu", str(paths.get("imu", root / "processed/imu")),
        "--orientation", str(paths.get("orientation", root / "processed/orientation")),
        "--out", str(root / "processed/reference"),
    ]
    return main(args)


def _out(root, name):
    return root / "processed/reference" / f"{name}.parquet"


def test_stage_writes_one_row_per_step_with_labels_and_accurate_angles(subject, tmp_path):
    root, name, truth = subject
    assert _run(root, name, _params(tmp_path)) == 0
    df = pd.read_parquet(_out(root, name))
    assert list(df.columns) == ["subject", "recording", "movement", "take", "step", "t", *ANGLES]
    meta = read_parquet_metadata(_out(root, name))
    assert meta["source"] == "imu" and meta["rate_hz"] == 40.0 and meta["subject"] == name
    assert meta["calibration"]["heading"] == "magnetometer"
    for rec, (t, q) in truth.items():
        g = df[df.recording == rec]
        assert (g.movement == rec.rsplit("_", 1)[0]).all() and (g["take"] == 1).all() and (g.subject == name).all()
        np.testing.assert_array_equal(g.step, np.arange(len(g)))
        np.testing.assert_allclose(g.t, g.step / 40.0)
        assert len(g) == int(np.floor(t[-1] * 40.0 + 1e-9)) + 1
        q40 = np.stack([np.interp(g.t, t, c) for c in q.T], axis=1)
        assert np.sqrt(((g[ANGLES].to_numpy() - q40) ** 2).mean(axis=0)).max() < 0.1


def test_rate_is_configurable(subject, tmp_path):
    root, name, _ = subject
    assert _run(root, name, _params(tmp_path, rate_hz=20.0)) == 0
    df = pd.read_parquet(_out(root, name))
    np.testing.assert_allclose(np.diff(df[df.recording == "elbow_flexion_1"].t), 0.05)
    assert read_parquet_metadata(_out(root, name))["rate_hz"] == 20.0


@pytest.mark.parametrize("how", ["subject_yaml", "config"])
def test_truth_source_resamples_the_truth_files(subject, tmp_path, how):
    root, name, truth = subject
    if how == "subject_yaml":
        (root / "raw" / name / "subject.yaml").write_text(SUBJECT_YAML.format(name=name, source="truth"))
        params = _params(tmp_path)
    else:
        params = _params(tmp_path, source="truth")
    (root / "processed/orientation" / f"{name}.parquet").unlink()  # not needed for truth
    assert _run(root, name, params) == 0
    df = pd.read_parquet(_out(root, name))
    assert read_parquet_metadata(_out(root, name))["source"] == "truth"
    t, q = truth["shoulder_flexion_1"]
    g = df[df.recording == "shoulder_flexion_1"]
    np.testing.assert_allclose(g[ANGLES].to_numpy(), np.stack([np.interp(g.t, t, c) for c in q.T], axis=1), atol=1e-9)


def _expect_failure(root, name, params, capsys, *fragments):
    other = _out(root, "other")
    write_parquet(pd.DataFrame({"x": [1]}), other)
    before = other.read_bytes()
    assert _run(root, name, params) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error:")
    for f in fragments:
        assert f in err, err
    assert not _out(root, name).exists()
    assert other.read_bytes() == before
    assert not [p for p in other.parent.iterdir() if p.name.startswith(".")]


def test_missing_orientation_table_fails_cleanly(subject, tmp_path, capsys):
    root, name, _ = subject
    (root / "processed/orientation" / f"{name}.parquet").unlink()
    _expect_failure(root, name, _params(tmp_path), capsys, f"orientation/{name}.parquet", "not found")


def test_missing_forearm_orientation_fails_naming_the_column(subject, tmp_path, capsys):
    root, name, _ = subject
    path = root / "processed/orientation" / f"{name}.parquet"
    ori = pd.read_parquet(path)
    write_parquet(ori.drop(columns=[c for c in ori.columns if c.startswith("forearm_")]), path, read_parquet_metadata(path))
    _expect_failure(root, name, _params(tmp_path), capsys, f"{name}.parquet", "forearm_qw")


def test_nan_quaternion_fails_naming_column_and_row(subject, tmp_path, capsys):
    root, name, _ = subject
    path = root / "processed/orientation" / f"{name}.parquet"
    ori = pd.read_parquet(path)
    ori.loc[7, "upper_arm_qx"] = np.nan
    write_parquet(ori, path, read_parquet_metadata(path))
    _expect_failure(root, name, _params(tmp_path), capsys, "upper_arm_qx", "row 7", "not a finite number")


def test_tables_that_do_not_match_fail(subject, tmp_path, capsys):
    root, name, _ = subject
    path = root / "processed/orientation" / f"{name}.parquet"
    ori = pd.read_parquet(path)
    write_parquet(ori.iloc[:-5], path, read_parquet_metadata(path))
    _expect_failure(root, name, _params(tmp_path), capsys, "do not match")


def test_truth_file_without_a_joint_column_fails(subject, tmp_path, capsys):
    root, name, _ = subject
    f = root / "raw" / name / "elbow_flexion_1.truth.csv"
    pd.read_csv(f).drop(columns=["SEIR_deg"]).to_csv(f, index=False)
    _expect_failure(root, name, _params(tmp_path, source="truth"), capsys, "elbow_flexion_1.truth.csv", "SEIR_deg")


def test_truth_file_with_repeated_time_fails(subject, tmp_path, capsys):
    root, name, _ = subject
    f = root / "raw" / name / "elbow_flexion_1.truth.csv"
    df = pd.read_csv(f)
    df.loc[10, "time"] = df.loc[9, "time"]
    df.to_csv(f, index=False)
    _expect_failure(root, name, _params(tmp_path, source="truth"), capsys, "elbow_flexion_1.truth.csv", "line 12, column time: timestamps must increase strictly")


def test_unknown_config_key_fails_naming_it(subject, tmp_path, capsys):
    root, name, _ = subject
    _expect_failure(root, name, _params(tmp_path, rate_hzz=40.0), capsys, "rate_hzz")


@pytest.mark.parametrize("key, value, fragment", [("source", "optical", "reference.source"), ("rate_hz", -1.0, "reference.rate_hz"), ("heading", "north", "reference.heading")])
def test_impossible_config_values_fail(subject, tmp_path, capsys, key, value, fragment):
    root, name, _ = subject
    _expect_failure(root, name, _params(tmp_path, **{key: value}), capsys, fragment)


def test_unknown_joint_in_calibration_pose_fails(subject, tmp_path, capsys):
    root, name, _ = subject
    y = root / "raw" / name / "subject.yaml"
    y.write_text(y.read_text() + "calibration_pose: {SFE: 0, ELB: 10}\n")
    _expect_failure(root, name, _params(tmp_path), capsys, "subject.yaml", "ELB")


def test_declared_calibration_pose_is_used_and_recorded(subject, tmp_path):
    root, name, _ = subject
    y = root / "raw" / name / "subject.yaml"
    # The synthetic takes all start in the zero pose; declaring another one shifts what the
    # static windows read as, consistently in every recording (the override repeats the pose).
    y.write_text(y.read_text() + "calibration_pose: {EFE: 20.0}\ncalibration_pose_overrides:\n  shoulder_rotation: {EFE: 20.0, SEIR: 0.0}\n")
    assert _run(root, name, _params(tmp_path, lowpass_hz=0.0)) == 0
    df = pd.read_parquet(_out(root, name))
    meta = read_parquet_metadata(_out(root, name))
    assert meta["calibration_pose_deg"] == {"EFE": 20.0}
    assert meta["calibration_pose_overrides_deg"] == {"shoulder_rotation": {"EFE": 20.0, "SEIR": 0.0}}
    first = df[df.step == 0]
    np.testing.assert_allclose(first["EFE_deg"], 20.0, atol=0.01)
