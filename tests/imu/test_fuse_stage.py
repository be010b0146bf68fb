"""The fuse stage: contract columns and metadata, clear errors on bad input, atomic output."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.spatial.transform import Rotation

from pipeline.config import shipped
from pipeline.imu.ekf import GRAVITY
from pipeline.io import read_parquet_metadata, write_parquet
from pipeline.stages import fuse

RATE = 100.0
FIELD = np.array([0.0, 20.0, -45.0])


def synthetic_imu(segments=("torso", "upper_arm"), mag_segments=("torso", "upper_arm"), seed=0) -> pd.DataFrame:
    """Two recordings of still, tilted sensors in the ingest contract's columns."""
    rng = np.random.default_rng(seed)
    parts = []
    for rec, (movement, take, n) in {"elbow_flexion_1": ("elbow_flexion", 1, 300),
                                     "elbow_flexion_2": ("elbow_flexion", 2, 250)}.items():  # fmt: skip
        cols: dict = {"recording": rec, "movement": movement, "take": take, "t": np.arange(n) / RATE}
        for i, seg in enumerate(segments):
            r = Rotation.from_euler("xy", [10.0 * (i + 1), -5.0], degrees=True)
            acc = r.inv().apply([0, 0, GRAVITY]) + rng.normal(0, 0.03, (n, 3))
            gyr = rng.normal(0, 0.002, (n, 3)) + 0.005
            mag = r.inv().apply(FIELD) + rng.normal(0, 0.3, (n, 3))
            for a, k in zip("xyz", range(3)):
                cols[f"{seg}_acc_{a}"] = acc[:, k]
                cols[f"{seg}_gyr_{a}"] = gyr[:, k]
                if seg in mag_segments:
                    cols[f"{seg}_mag_{a}"] = mag[:, k]
        parts.append(pd.DataFrame(cols))
    return pd.concat(parts, ignore_index=True)


META = {"subject": "s1", "sample_rate_hz": RATE, "sensors": {"torso": {"id": "a", "mounting_wxyz": None}},
        "body": {}, "reference_source": "imu"}  # fmt: skip


@pytest.fixture
def dirs(tmp_path):
    imu, out = tmp_path / "imu", tmp_path / "orientation"
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"fusion": shipped("fusion")}))
    return imu, out, params


def run(dirs, subject="s1", params=None):
    imu, out, default_params = dirs
    return fuse.main([subject, "--imu", str(imu), "--out", str(out), "--params", str(params or default_params)])


def test_writes_contract_columns_and_metadata(dirs):
    imu_dir, out_dir, _ = dirs
    table = synthetic_imu()
    write_parquet(table, imu_dir / "s1.parquet", META)
    assert run(dirs) == 0
    ori = pd.read_parquet(out_dir / "s1.parquet")
    expected = ["recording", "movement", "take", "t"] + [
        f"{seg}_{kind}{a}"
        for seg in ("torso", "upper_arm")
        for kind, axes in (("q", "wxyz"), ("bias_", "xyz"), ("std_", "xyz"))
        for a in axes
    ]
    assert list(ori.columns) == expected
    pd.testing.assert_frame_equal(ori[["recording", "movement", "take", "t"]], table[["recording", "movement", "take", "t"]])
    q = ori[[f"torso_q{c}" for c in "wxyz"]].to_numpy()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    # sensor -> earth: the torso sensor's measured gravity maps onto earth +z
    last = table.index[table["recording"] == "elbow_flexion_1"][-1]
    r = Rotation.from_quat(q[last, [1, 2, 3, 0]])
    acc = table.loc[last, [f"torso_acc_{a}" for a in "xyz"]].to_numpy(dtype=float)
    assert np.degrees(np.arccos(r.apply(acc / np.linalg.norm(acc))[2])) < 1.0
    assert (ori[[f"upper_arm_std_{a}" for a in "xyz"]].to_numpy() > 0).all()
    meta = read_parquet_metadata(out_dir / "s1.parquet")
    assert meta["subject"] == "s1" and meta["sample_rate_hz"] == RATE and meta["magnetometer"] is True
    assert meta["sensors"] == META["sensors"] and meta["fusion"]["use_magnetometer"] is True


def test_recordings_are_fused_independently(dirs):
    """The second recording starts from a fresh filter: same result whatever precedes it."""
    imu_dir, out_dir, _ = dirs
    table = synthetic_imu()
    write_parquet(table, imu_dir / "s1.parquet", META)
    second = table[table["recording"] == "elbow_flexion_2"].reset_index(drop=True)
    write_parquet(second, imu_dir / "s2.parquet", {**META, "subject": "s2"})
    assert run(dirs, "s1") == 0 and run(dirs, "s2") == 0
    a = pd.read_parquet(out_dir / "s1.parquet")
    a = a[a["recording"] == "elbow_flexion_2"].reset_index(drop=True)
    pd.testing.assert_frame_equal(a, pd.read_parquet(out_dir / "s2.parquet"))


def test_magnetometer_flag_false_without_field_or_when_disabled(dirs, tmp_path):
    imu_dir, out_dir, _ = dirs
    write_parquet(synthetic_imu(mag_segments=("torso",)), imu_dir / "s1.parquet", META)
    assert run(dirs) == 0
    assert read_parquet_metadata(out_dir / "s1.parquet")["magnetometer"] is False
    write_parquet(synthetic_imu(), imu_dir / "s1.parquet", META)
    params = tmp_path / "nomag.yaml"
    params.write_text(yaml.safe_dump({"fusion": {**shipped("fusion"), "use_magnetometer": False}}))
    assert run(dirs, params=params) == 0
    assert read_parquet_metadata(out_dir / "s1.parquet")["magnetometer"] is False


def test_missing_input(dirs, capsys):
    assert run(dirs, "nobody") == 2
    err = capsys.readouterr().err
    assert "nobody.parquet" in err and "not found" in err
    assert not dirs[1].exists() or not any(dirs[1].iterdir())


@pytest.mark.parametrize(
    ("fusion", "message"),
    [({"gyro_nosie": 0.01}, "gyro_nosie"), ({"gyro_noise": -1.0}, "gyro_noise must be > 0"), ({"acc_gate": "big"}, "acc_gate")],
)
def test_bad_params(dirs, tmp_path, capsys, fusion, message):
    imu_dir, out_dir, _ = dirs
    write_parquet(synthetic_imu(), imu_dir / "s1.parquet", META)
    params = tmp_path / "bad.yaml"
    params.write_text(yaml.safe_dump({"fusion": {**shipped("fusion"), **fusion}}))
    assert run(dirs, params=params) == 2
    err = capsys.readouterr().err
    assert message in err and "bad.yaml" in err
    assert not (out_dir / "s1.parquet").exists()


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda t: t.drop(columns="t"), "missing column(s) t"),
        (lambda t: t.drop(columns="torso_gyr_y"), "segment 'torso': missing column(s) torso_gyr_y"),
        (lambda t: t.drop(columns="torso_mag_z"), "incomplete magnetometer"),
        (lambda t: t.assign(upper_arm_acc_z=t["upper_arm_acc_z"].where(t.index != 7, np.nan)), "'upper_arm_acc_z' row 7"),
    ],
)
def test_bad_input_leaves_previous_output_intact(dirs, capsys, mutate, message):
    imu_dir, out_dir, _ = dirs
    write_parquet(synthetic_imu(), imu_dir / "other.parquet", {**META, "subject": "other"})
    write_parquet(synthetic_imu(), imu_dir / "s1.parquet", META)
    assert run(dirs, "other") == 0 and run(dirs, "s1") == 0
    before = {p.name: p.read_bytes() for p in out_dir.iterdir()}
    write_parquet(mutate(synthetic_imu()), imu_dir / "s1.parquet", META)
    assert run(dirs, "s1") == 2
    err = capsys.readouterr().err
    assert message in err and "s1.parquet" in err
    assert {p.name: p.read_bytes() for p in out_dir.iterdir()} == before  # untouched, no temp files


def test_missing_sample_rate(dirs, capsys):
    imu_dir, _, _ = dirs
    write_parquet(synthetic_imu(), imu_dir / "s1.parquet", {k: v for k, v in META.items() if k != "sample_rate_hz"})
    assert run(dirs) == 2
    assert "sample_rate_hz" in capsys.readouterr().err
