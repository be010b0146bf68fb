"""subject.yaml parsing: the shipped subject loads; typos, unknown segments and units are rejected
with an error that names the file."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pipeline.errors import ConfigError
from pipeline.imu.formats import (
    SEGMENTS,
    load_subject,
    parse_recording_name,
    subject_from_dict,
)

ROOT = Path(__file__).resolve().parents[2]


def _valid() -> dict:
    return {
        "subject": "s1",
        "sample_rate_hz": 100,
        "reference_source": "imu",
        "body": {"height_m": 1.8, "mass_kg": 80},
        "sensors": [
            {"id": "a1", "segment": "upper_arm", "units": {"acc": "g", "gyr": "deg/s"}, "mounting_wxyz": [1, 0, 0, 0]},
            {"id": "a2", "segment": "forearm", "units": {"acc": "m/s^2", "gyr": "rad/s", "mag": "gauss"}},
        ],
    }


def _write(tmp_path: Path, data: dict, name: str = "s1") -> Path:
    d = tmp_path / name
    d.mkdir()
    (d / "subject.yaml").write_text(yaml.safe_dump(data))
    return d


def _error(tmp_path: Path, data: dict) -> str:
    d = _write(tmp_path, data)
    with pytest.raises(ConfigError) as exc:
        load_subject(d)
    msg = str(exc.value)
    assert str(d / "subject.yaml") in msg, msg
    return msg


def test_shipped_virtual_subject_loads():
    spec = load_subject(ROOT / "raw" / "virtual_01")
    assert spec.name == "virtual_01"
    assert spec.segments == ("torso", "upper_arm", "forearm") == SEGMENTS[:3]
    assert spec.sample_rate_hz == 100.0
    assert spec.reference_source == "imu"
    cols = spec.csv_columns()
    assert cols[0] == "time" and len(cols) == 1 + 3 * 9
    assert len(spec.recordings()) == 8
    assert all(not p.name.endswith(".truth.csv") for p in spec.recordings())
    assert set(spec.calibration_pose) == {"SFE", "SAA", "SEIR", "EFE", "FPS"}
    assert 80.0 < spec.pose_for("shoulder_rotation")["EFE"] < 100.0 and spec.pose_for("elbow_flexion")["EFE"] < 20.0


def test_valid_spec_parses_units_and_defaults(tmp_path):
    spec = load_subject(_write(tmp_path, _valid()))
    ua, fa = spec.sensor("upper_arm"), spec.sensor("forearm")
    assert (ua.units.acc, ua.units.gyr, ua.units.mag) == ("g", "deg/s", None)
    assert fa.has_mag and fa.columns("mag") == ["a2_mag_x", "a2_mag_y", "a2_mag_z"]
    assert ua.mounting_wxyz == (1.0, 0.0, 0.0, 0.0) and fa.mounting_wxyz is None
    assert spec.segments == ("upper_arm", "forearm")
    assert spec.csv_columns() == ["time", *ua.csv_columns(), *fa.csv_columns()]


def test_round_trip_through_yaml_dict(tmp_path):
    data = _valid()
    data.update(calibration_pose={"SAA": -7, "EFE": 8.5}, calibration_pose_overrides={"shoulder_rotation": {"EFE": 90}})
    spec = load_subject(_write(tmp_path, data))
    again = subject_from_dict(spec.to_yaml_dict(), "x")
    assert again.sensors == spec.sensors and again.body == spec.body and again.sample_rate_hz == spec.sample_rate_hz
    assert again.calibration_pose == spec.calibration_pose == {"SAA": -7.0, "EFE": 8.5}
    assert again.calibration_pose_overrides == spec.calibration_pose_overrides == {"shoulder_rotation": {"EFE": 90.0}}


def test_calibration_pose_defaults_to_zero_and_overrides_apply_per_movement(tmp_path):
    assert load_subject(_write(tmp_path, _valid(), "s1")).pose_for("elbow_flexion") == dict.fromkeys(("SFE", "SAA", "SEIR", "EFE", "FPS"), 0.0)
    data = _valid()
    data.update(calibration_pose={"SAA": -7, "EFE": 8.5}, calibration_pose_overrides={"shoulder_rotation": {"SEIR": 0, "EFE": 90}})
    spec = subject_from_dict(data, "x")
    assert spec.pose_for("elbow_flexion") == {"SFE": 0.0, "SAA": -7.0, "SEIR": 0.0, "EFE": 8.5, "FPS": 0.0}
    assert spec.pose_for("shoulder_rotation") == {"SFE": 0.0, "SAA": -7.0, "SEIR": 0.0, "EFE": 90.0, "FPS": 0.0}
    written = subject_from_dict(_valid(), "x").to_yaml_dict()
    assert "calibration_pose" not in written and "calibration_pose_overrides" not in written  # zero pose: nothing declared


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(calibration_pose={"SFE": 0, "ELB": 10}), "calibration_pose: unknown joint 'ELB'"),
        (lambda d: d.update(calibration_pose={"EFE": "ninety"}), "calibration_pose.EFE: expected a finite number"),
        (lambda d: d.update(calibration_pose={"EFE": True}), "calibration_pose.EFE: expected a finite number"),
        (lambda d: d.update(calibration_pose=[0, 0, 0, 0, 0]), "calibration_pose: expected a mapping"),
        (lambda d: d.update(calibration_pose_overrides={"wrist_flexion": {"EFE": 90}}), "calibration_pose_overrides: unknown movement 'wrist_flexion'"),
        (lambda d: d.update(calibration_pose_overrides={"shoulder_rotation": {"WFE": 5}}), "calibration_pose_overrides.shoulder_rotation: unknown joint 'WFE'"),
        (lambda d: d.update(calibration_pose_overrides={"shoulder_rotation": {"EFE": float("nan")}}), "calibration_pose_overrides.shoulder_rotation.EFE"),
        (lambda d: d.update(calibration_pose_overrides=[{"EFE": 90}]), "calibration_pose_overrides: expected a mapping"),
    ],
)
def test_bad_calibration_pose_is_rejected(tmp_path, mutate, expected):
    data = _valid()
    mutate(data)
    assert expected in _error(tmp_path, data)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(sampel_rate_hz=d.pop("sample_rate_hz")), "unknown key 'sampel_rate_hz'"),
        (lambda d: d["sensors"][0].update(segmnt="forearm"), "sensors[0]: unknown key 'segmnt'"),
        (lambda d: d["sensors"][1]["units"].update(gyro="rad/s"), "sensors[1].units: unknown key 'gyro'"),
        (lambda d: d["body"].update(hieght_m=1.7), "body: unknown key 'hieght_m'"),
    ],
)
def test_typo_in_a_key_is_rejected(tmp_path, mutate, expected):
    data = _valid()
    mutate(data)
    assert expected in _error(tmp_path, data)


def test_unknown_segment_is_rejected(tmp_path):
    data = _valid()
    data["sensors"][1]["segment"] = "shin"
    msg = _error(tmp_path, data)
    assert "sensors[1].segment: unknown segment 'shin'" in msg and "a2" in msg


@pytest.mark.parametrize("quantity, unit", [("acc", "m/s2"), ("gyr", "rpm"), ("mag", "T")])
def test_unknown_unit_is_rejected(tmp_path, quantity, unit):
    data = _valid()
    data["sensors"][1]["units"][quantity] = unit
    assert f"sensors[1].units.{quantity}: unknown unit '{unit}'" in _error(tmp_path, data)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d["sensors"][1].update(segment="upper_arm"), "segment upper_arm given more than once"),
        (lambda d: d["sensors"][1].update(id="a1"), "id a1 given more than once"),
        (lambda d: d["sensors"][0].update(mounting_wxyz=[1, 1, 0, 0]), "not a unit quaternion"),
        (lambda d: d["sensors"][0].update(mounting_wxyz=[1, 0, 0]), "list of 4 finite numbers"),
        (lambda d: d["sensors"][0].update(id="arm-1"), "must be letters and digits"),
        (lambda d: d.update(sample_rate_hz=-5), "sample_rate_hz: expected a positive number"),
        (lambda d: d.update(reference_source="optical"), "reference_source: 'optical'"),
        (lambda d: d.pop("sensors"), "missing required key 'sensors'"),
        (lambda d: d.update(subject="someone_else"), "differs from its directory name"),
    ],
)
def test_inconsistent_spec_is_rejected(tmp_path, mutate, expected):
    data = _valid()
    mutate(data)
    assert expected in _error(tmp_path, data)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="subject description not found"):
        load_subject(tmp_path)
    (tmp_path / "subject.yaml").write_text("sensors: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_subject(tmp_path)


@pytest.mark.parametrize(
    "stem, task, take",
    [
        ("shoulder_flexion_2", "shoulder_flexion", 2),
        ("elbow_flexion_10", "elbow_flexion", 10),
        ("shoulder_flexion", "shoulder_flexion", 1),
        ("rest", "rest", 1),
        ("rest_3", "rest", 3),
        ("free_living", "free_living", 1),
        ("free_living_2", "free_living", 2),
        ("tap10s_1", "tap10s", 1),
        ("wrist_flexion_1", "wrist_flexion", 1),
    ],
)
def test_recording_names_are_a_task_and_a_take(stem, task, take):
    assert parse_recording_name(stem, "f") == (task, take)


@pytest.mark.parametrize("bad", ["Rest", "free-living", "rest__1", "1_rest", "rest_", "_rest", "rest_1a", "walk_10_m", "rest 1", ""])
def test_names_that_are_neither_task_nor_task_take_are_rejected(bad):
    with pytest.raises(ConfigError, match=r"f: recording name .* is not <task> or <task>_<take>: a task is lowercase words"):
        parse_recording_name(bad, "f")


@pytest.mark.parametrize("bad", ["rest_0", "rest_01", "elbow_flexion_0"])
def test_take_zero_or_with_a_leading_zero_is_rejected(bad):
    with pytest.raises(ConfigError, match="is not an integer >= 1 without leading zeros"):
        parse_recording_name(bad, "f")
