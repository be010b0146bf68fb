"""The importer of the paper's eight recordings: layout, the README's movement labels checked against
the IMU data, the joint-angle mapping, and ingest of the result. Needs ../shared (skipped without)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.config import from_conf
from pipeline.errors import DataError
from pipeline.imu import endrei
from pipeline.imu.formats import TRUTH_COLUMNS, load_subject
from pipeline.imu.ingest import IngestConfig, ingest_subject
from pipeline.stages import ingest as stage

INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped


@pytest.fixture(scope="module")
def imported(endrei_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("raw") / "endrei2025"
    endrei.import_endrei(endrei_dir, out)
    return out


@pytest.fixture(scope="module")
def sources(endrei_dir) -> dict[int, np.ndarray]:
    return {k: endrei.read_source(endrei_dir / f"ref_motion_{k}.txt") for k in endrei.RECORDINGS}


def test_layout_and_subject_yaml(imported, sources):
    spec = load_subject(imported)
    assert spec.reference_source == "truth" and spec.sample_rate_hz == 40.0
    assert spec.segments == ("upper_arm", "forearm")
    assert spec.sensor("forearm").id == "elbow" and spec.sensor("upper_arm").id == "shoulder"
    assert sorted(p.stem for p in spec.recordings()) == sorted(endrei.RECORDINGS.values())
    for k, name in endrei.RECORDINGS.items():
        csv = pd.read_csv(imported / f"{name}.csv")
        assert list(csv.columns) == spec.csv_columns() and len(csv) == len(sources[k])
        np.testing.assert_allclose(csv["time"], np.arange(len(csv)) / 40.0)
        np.testing.assert_allclose(csv[["elbow_acc_x", "elbow_acc_y", "elbow_acc_z"]], sources[k][:, 5:8])
        np.testing.assert_allclose(csv[["shoulder_gyr_x", "shoulder_gyr_y", "shoulder_gyr_z"]], sources[k][:, 14:17])
        truth = pd.read_csv(imported / f"{name}.truth.csv")
        assert list(truth.columns) == ["time", *TRUTH_COLUMNS] and len(truth) == len(csv)


def test_imported_recordings_ingest(imported, tmp_path):
    table, meta = ingest_subject(imported, INGEST)
    assert meta["reference_source"] == "truth" and meta["sample_rate_hz"] == 40.0
    assert set(meta["sensors"]) == {"upper_arm", "forearm"}
    assert meta["sensors"]["forearm"] == {"id": "elbow", "mounting_wxyz": None}
    assert table["recording"].nunique() == 8 and len(table) == 2281
    assert not any(c.startswith("torso_") for c in table.columns)
    assert stage.main(["endrei2025", "--raw", str(imported.parent), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "endrei2025.parquet").exists()


def test_readme_movement_labels_agree_with_the_imu_data(sources):
    """(0,1) flexion, (2,3) abduction, (4,5) elbow flexion, (6,7) rotation, from the IMUs alone:
    elevation of the upper arm; elbow flexion with the upper arm still; the forearm turning about
    the vertical with the elbow bent; flexion and abduction about different upper-arm axes."""
    ev = {k: endrei.movement_evidence(d) for k, d in sources.items()}
    expected = {0: "shoulder elevation", 1: "shoulder elevation", 2: "shoulder elevation", 3: "shoulder elevation",
                4: "elbow_flexion", 5: "elbow_flexion", 6: "shoulder_rotation", 7: "shoulder_rotation"}
    assert {k: e.movement() for k, e in ev.items()} == expected
    for k in (4, 5):
        assert ev[k].upper_arm_tilt < 20.0 and ev[k].forearm_tilt > 100.0
    for k in (6, 7):
        assert 60.0 < ev[k].forearm_tilt < 100.0 and ev[k].upper_arm_tilt < 30.0

    def angle(a, b):
        return np.rad2deg(np.arccos(np.clip(a @ b, -1, 1)))

    assert angle(ev[0].upper_arm_axis, ev[1].upper_arm_axis) < 20.0
    assert angle(ev[2].upper_arm_axis, ev[3].upper_arm_axis) < 20.0
    assert angle(ev[0].upper_arm_axis, ev[2].upper_arm_axis) > 60.0
    # Which pair is abduction: the authors' plane of elevation (shoulder z) goes lateral in (2,3) only.
    plane_at_peak = {k: d[np.argmax(d[:, 3]), 4] for k, d in sources.items() if k < 4}
    assert abs(plane_at_peak[0]) < 15 and abs(plane_at_peak[1]) < 15
    assert plane_at_peak[2] < -25 and plane_at_peak[3] < -25


def test_mapped_angles(imported):
    truth = {name: pd.read_csv(imported / f"{name}.truth.csv") for name in endrei.RECORDINGS.values()}
    for df in truth.values():
        np.testing.assert_allclose(df.iloc[0, 1:].to_numpy(float), 0.0, atol=1e-9)  # relative to the first row
    for take in (1, 2):
        flex = truth[f"shoulder_flexion_{take}"]
        assert flex["SFE_deg"].max() > 60 and flex["SAA_deg"].abs().max() < 15 and flex["EFE_deg"].abs().max() < 5
        abd = truth[f"shoulder_abduction_{take}"]
        assert abd["SAA_deg"].min() < -25 and abd["SAA_deg"].min() > -80  # scapular-plane elevation
        elbow = truth[f"elbow_flexion_{take}"]
        assert elbow["EFE_deg"].max() > 100 and elbow["SFE_deg"].abs().max() < 10 and elbow["SAA_deg"].abs().max() < 10
        rot = truth[f"shoulder_rotation_{take}"]
        assert rot["EFE_deg"].max() > 70


def test_mapping_conventions():
    """Pure elevation in the sagittal plane is flexion; opposite plane and axial angles cancel at
    the hanging pose (the singularity of the authors' sequence); elbow y is EFE."""
    zero = np.zeros(5)
    flex = endrei.authors_to_joint_angles(np.array([[0, 0, 0, 40.0, 0]]))[0]
    np.testing.assert_allclose(flex, [40.0, 0, 0, 0, 0], atol=1e-9)
    cancel = endrei.authors_to_joint_angles(np.array([[0, 0, -55.0, 0, 55.0]]))[0]
    np.testing.assert_allclose(cancel, zero, atol=1e-9)
    lateral = endrei.authors_to_joint_angles(np.array([[0, 0, 0, 60.0, -90.0]]))[0]
    assert lateral[1] == pytest.approx(-60.0) and abs(lateral[0]) < 1e-6  # plane -90°: abduction
    ext = endrei.authors_to_joint_angles(np.array([[0, 0, -20.0, 0, 0]]))[0]
    assert ext[2] == pytest.approx(20.0)  # x negative = external rotation (SEIR +)
    elbow = endrei.authors_to_joint_angles(np.array([[90.0, 10.0, 0, 0, 0]]))[0]
    np.testing.assert_allclose(elbow, [0, 0, 0, 90.0, 10.0], atol=1e-9)


def test_bad_source_files(tmp_path, endrei_dir):
    with pytest.raises(DataError, match="missing source file"):
        endrei.import_endrei(tmp_path, tmp_path / "out")
    bad = tmp_path / "ref_motion_0.txt"
    bad.write_text("1 2 3\n4 5 6\n")
    with pytest.raises(DataError, match="ref_motion_0.txt: expected 17 columns, found 3"):
        endrei.read_source(bad)
    assert not (tmp_path / "out").exists()
