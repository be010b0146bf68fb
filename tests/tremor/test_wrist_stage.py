"""Stage tremor on every kind of subject: the wrist path from the ingest table for a wrist-only
subject (raw/virtual_03), both sections for a subject with arm and wrist sensors, a clear refusal
for a subject with neither, and a bad wrist recording named."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest
import yaml

from pipeline.config import PARAMS_FILE, from_conf
from pipeline.imu.ingest import IngestConfig, ingest_subject
from pipeline.stages import ingest, tremor
from pipeline.tremor.sensors import tremor_paths, wrist_recordings
from pipeline.tremor.wrist import SCHEMA
from tests.tremor.test_stage import _params

ROOT = PARAMS_FILE.parent
WRIST = "virtual_03"
ARM = "virtual_02"
INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped
TRUTH = yaml.safe_load((ROOT / "raw" / WRIST / "tremor.truth.yaml").read_text())


def _run(tmp_path, raw, subject: str, params: str | None = None) -> int:
    """ingest then tremor for ``subject`` under ``raw``; the tremor stage's exit status."""
    params = params or str(PARAMS_FILE)
    w = tmp_path / "work"
    assert ingest.main([subject, "--params", params, "--raw", str(raw), "--out", str(w / "imu")]) == 0
    return tremor.main([subject, "--params", params, "--raw", str(raw), "--imu", str(w / "imu"),
                        "--orientation", str(w / "ori"), "--out", str(w / "tremor")])


def _doc(tmp_path, subject: str) -> dict:
    return json.loads((tmp_path / "work" / "tremor" / f"{subject}.json").read_text())


@pytest.mark.parametrize("segments, joints, distal", [
    (("torso", "upper_arm", "forearm"), True, None), (("wrist",), False, "wrist"), (("hand",), False, "hand"),
    (("upper_arm", "forearm", "wrist", "hand"), True, "wrist"), (("forearm", "hand"), False, "hand"), (("torso",), False, None),
])
def test_the_paths_follow_the_sensors(segments, joints, distal):
    paths = tremor_paths(segments)
    assert (paths.joints, paths.distal) == (joints, distal)


def test_a_wrist_only_subject_gets_the_wrist_path_from_every_task(tmp_path):
    assert _run(tmp_path, ROOT / "raw", WRIST) == 0
    doc = _doc(tmp_path, WRIST)
    assert doc["schema"] == SCHEMA and doc["subject"] == WRIST and doc["sensor"] == {"id": "imu1", "segment": "wrist"}
    assert {r["recording"]: r["task"] for r in doc["recordings"]} == {"drinking": "drinking", "posture": "posture", "rest_1": "rest", "rest_2": "rest"}
    assert doc["tremor"] and doc["frequency_hz"] == pytest.approx(TRUTH["frequency_hz"], abs=0.05)
    assert doc["amplitude_deg_s"]["mean"] == pytest.approx(TRUTH["amplitude_deg_s"], rel=0.05)
    assert doc["modulation_depth"] == pytest.approx(TRUTH["modulation_depth"], abs=0.05)
    assert doc["modulation_hz"] == pytest.approx(TRUTH["modulation_hz"], abs=0.02)
    for r in doc["recordings"]:
        truth = TRUTH["recordings"][r["recording"]]["windows"]
        assert [w["tremor"] for w in r["windows"]] == truth["tremor"], r["recording"]
        assert [w["at_rest"] for w in r["windows"]] == truth["at_rest"], r["recording"]
    psd = doc["spectrum"]["psd_deg2_s2_per_hz"]
    assert set(psd) == {"tremor", "all"} and len(psd["tremor"]) == len(doc["spectrum"]["frequency_hz"])


def test_the_wrist_path_reads_the_ingest_table_as_the_raw_files_hold_it():
    table, meta = ingest_subject(ROOT / "raw" / WRIST, INGEST)
    recs = wrist_recordings(table, meta, "wrist", {}, "table")
    raw = pd.read_csv(ROOT / "raw" / WRIST / "rest_1.csv")
    rec = next(r for r in recs if r.name == "rest_1")
    assert (rec.task, rec.take, rec.rate_hz) == ("rest", 1, 100.0) and len(rec.t) == len(raw)
    assert rec.gyr_rad_s[:, 0] == pytest.approx(raw["imu1_gyr_x"].to_numpy() * 3.141592653589793 / 180, abs=1e-9)


def _arm_and_wrist(tmp_path):
    """virtual_02 (one take per movement) with one more sensor, on the wrist, reading what its
    forearm sensor reads."""
    raw = tmp_path / "raw"
    d = raw / ARM
    shutil.copytree(ROOT / "raw" / ARM, d)
    spec = yaml.safe_load((d / "subject.yaml").read_text())
    forearm = next(s for s in spec["sensors"] if s["segment"] == "forearm")
    spec["sensors"].append({"id": "imuw", "segment": "wrist", "units": {k: v for k, v in forearm["units"].items() if k != "mag"}})
    (d / "subject.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    for f in sorted(d.glob("*_2*.csv")):
        f.unlink()
    for f in sorted(d.glob("*_1.csv")):
        df = pd.read_csv(f)
        for q in ("acc", "gyr"):
            for a in "xyz":
                df[f"imuw_{q}_{a}"] = df[f"{forearm['id']}_{q}_{a}"]
        df.to_csv(f, index=False)
    return raw


def test_a_subject_with_arm_and_wrist_sensors_gets_both_sections(tmp_path):
    raw = _arm_and_wrist(tmp_path)
    assert _run(tmp_path, raw, ARM, _params(tmp_path, reference={"source": "truth"})) == 0
    doc = _doc(tmp_path, ARM)
    assert doc["schema"] == "tremor/1" and doc["axes"] == ["SFE", "EFE"]
    wrist = doc["wrist"]
    assert wrist["schema"] == SCHEMA and wrist["sensor"]["segment"] == "wrist" and len(wrist["recordings"]) == 4
    assert wrist["tremor"] and wrist["frequency_hz"] == pytest.approx(doc["dominant_hz"], abs=0.1)


def test_a_subject_with_neither_kind_of_sensor_is_refused_naming_its_description(tmp_path, capsys):
    raw = tmp_path / "raw"
    shutil.copytree(ROOT / "raw" / WRIST, raw / WRIST)
    spec = yaml.safe_load((raw / WRIST / "subject.yaml").read_text())
    spec["sensors"][0]["segment"] = "torso"
    (raw / WRIST / "subject.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    assert tremor.main([WRIST, "--raw", str(raw), "--imu", str(tmp_path / "imu"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "virtual_03/subject.yaml" in err and "no sensor the tremor stage can read (segments torso)" in err
    assert not (tmp_path / "out").exists()


def test_a_too_short_wrist_recording_is_an_error_naming_its_file(tmp_path, capsys):
    raw = tmp_path / "raw"
    shutil.copytree(ROOT / "raw" / WRIST, raw / WRIST)
    short = raw / WRIST / "rest_2.csv"
    pd.read_csv(short).iloc[:300].to_csv(short, index=False)
    assert _run(tmp_path, raw, WRIST) == 2
    err = capsys.readouterr().err
    assert "rest_2.csv" in err and "needs at least 4 s" in err
    assert not (tmp_path / "work" / "tremor" / f"{WRIST}.json").exists()


def test_a_missing_ingest_table_is_named(tmp_path, capsys):
    assert tremor.main([WRIST, "--imu", str(tmp_path / "none"), "--out", str(tmp_path / "out")]) == 2
    assert "none/virtual_03.parquet" in capsys.readouterr().err

