"""Reference recordings: the parquet contract → Reference objects, and the errors a bad file gives."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import DataError
from pipeline.io import write_parquet
from pipeline.sim.references import (
    ANGLE_COLUMNS,
    MOVEMENTS,
    load_references,
    make_reference_parquet,
    movement_groups,
    synthetic_angles_deg,
)


def test_fixture_loads_into_one_reference_per_recording_with_radians_and_zero_wrist(tmp_path):
    path = make_reference_parquet(tmp_path, takes=2, n_steps=(240, 300))
    refs = load_references([path])
    assert len(refs) == 2 * len(MOVEMENTS)
    assert movement_groups(refs) == sorted(MOVEMENTS)
    by_name = {r.name: r for r in refs}
    ref = by_name["S01/elbow_flexion_2"]
    assert ref.q_ref.shape == (300, 7) and ref.dt == pytest.approx(0.025)
    t = np.arange(300) / 40.0
    np.testing.assert_allclose(ref.q_ref[:, :5], np.deg2rad(synthetic_angles_deg("elbow_flexion", t)))
    assert np.all(ref.q_ref[:, 5:] == 0.0)
    assert ref.movement == "elbow_flexion" and ref.group == sorted(MOVEMENTS).index("elbow_flexion")
    np.testing.assert_allclose(ref.qd_ref[1:-1], (ref.q_ref[2:] - ref.q_ref[:-2]) / 0.05)


def test_directory_of_subjects_shares_movement_groups(tmp_path):
    make_reference_parquet(tmp_path, subject="S01", movements=["elbow_flexion"], takes=1, n_steps=50)
    make_reference_parquet(tmp_path, subject="S02", movements=["elbow_flexion", "shoulder_flexion"], takes=1, n_steps=60)
    refs = load_references(tmp_path)
    assert [r.name for r in refs] == ["S01/elbow_flexion_1", "S02/elbow_flexion_1", "S02/shoulder_flexion_1"]
    assert [r.group for r in refs] == [0, 0, 1]


def _write(tmp_path, df, meta=None):
    path = tmp_path / "bad.parquet"
    write_parquet(df, path, {"rate_hz": 40.0, "source": "truth", "subject": "S01"} if meta is None else meta)
    return path


def _frame(n=20):
    df = pd.DataFrame({"subject": "S01", "recording": "elbow_flexion_1", "movement": "elbow_flexion", "take": 1,
                       "step": np.arange(n), "t": np.arange(n) / 40.0})
    for c in ANGLE_COLUMNS:
        df[c] = 10.0
    return df


@pytest.mark.parametrize(
    "mutate, meta, message",
    [
        (lambda d: d.drop(columns=["EFE_deg"]), None, "missing columns ['EFE_deg']"),
        (lambda d: d.assign(SAA_deg=np.where(d.step == 7, np.nan, 1.0)), None, "column SAA_deg row 7"),
        (lambda d: d.assign(step=d.step.where(d.step < 5, d.step + 1)), None, "step is not 0, 1, 2"),
        (lambda d: d.iloc[:2], None, "need at least 3"),
        (lambda d: d, {"source": "imu"}, "lacks 'rate_hz'"),
    ],
)
def test_bad_reference_file_is_a_data_error_naming_file_and_problem(tmp_path, mutate, meta, message):
    path = _write(tmp_path, mutate(_frame()), meta)
    with pytest.raises(DataError, match="bad.parquet") as err:
        load_references([path])
    assert message in str(err.value)


def test_missing_file_and_mixed_rates_are_errors(tmp_path):
    with pytest.raises(DataError, match="not found"):
        load_references([tmp_path / "nope.parquet"])
    a = make_reference_parquet(tmp_path, subject="S01", movements=["elbow_flexion"], takes=1, n_steps=20)
    b = make_reference_parquet(tmp_path, subject="S02", movements=["elbow_flexion"], takes=1, n_steps=20, rate_hz=50.0)
    with pytest.raises(DataError, match="rate_hz=50.0 differs"):
        load_references([a, b])
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataError, match="no reference parquet"):
        load_references(empty)
