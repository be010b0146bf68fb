"""The virtual subject generator: seeded, the physics of its signals, the movement protocol, and the
committed raw/virtual_01 is exactly what the generator writes for seed 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from pipeline import arm
from pipeline.config import from_conf
from pipeline.imu.formats import MOVEMENTS, TRUTH_COLUMNS, load_subject
from pipeline.imu.ingest import IngestConfig, ingest_subject
from pipeline.imu.virtual_subject import (
    GRAVITY,
    GeneratorConfig,
    NoiseModel,
    draw_sensor_errors,
    generate_subject,
    simulate_recording,
)

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "raw" / "virtual_01"
INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped
NOISELESS = NoiseModel(acc_sigma=0.0, gyr_sigma=0.0, mag_sigma=0.0, gyr_bias_deg_s=(0.0, 0.0), acc_bias=0.0)
PRIMARY = {"shoulder_flexion": "SFE", "shoulder_abduction": "SAA", "shoulder_rotation": "SEIR", "elbow_flexion": "EFE"}


@pytest.fixture(scope="module")
def noiseless() -> dict:
    cfg = GeneratorConfig(noise=NOISELESS)
    rng = np.random.default_rng(5)
    errors = draw_sensor_errors(cfg.sensors, cfg.noise, rng)
    return {"cfg": cfg, "errors": errors, "recs": {m: simulate_recording(m, cfg, errors, 0.7, rng) for m in MOVEMENTS}}


def test_committed_subject_is_the_generator_output_for_seed_1(tmp_path):
    out = tmp_path / "virtual_01"
    generate_subject(out, seed=1)
    shipped = sorted(p.name for p in SHIPPED.iterdir())
    assert sorted(p.name for p in out.iterdir()) == shipped
    for name in shipped:
        assert (out / name).read_bytes() == (SHIPPED / name).read_bytes(), f"raw/virtual_01/{name} is stale: regenerate"


def test_seed_determines_the_output(tmp_path):
    kw = dict(cfg=GeneratorConfig(takes=1), movements=("elbow_flexion",))
    a = generate_subject(tmp_path / "a" / "s", seed=3, **kw)
    b = generate_subject(tmp_path / "b" / "s", seed=3, **kw)
    c = generate_subject(tmp_path / "c" / "s", seed=4, **kw)
    read = lambda spec: (spec.directory / "elbow_flexion_1.csv").read_bytes()  # noqa: E731
    assert read(a) == read(b) != read(c)


def test_shipped_protocol():
    spec = load_subject(SHIPPED)
    assert spec.sample_rate_hz == 100.0 and spec.reference_source == "imu"
    assert spec.segments == ("torso", "upper_arm", "forearm")
    for movement in MOVEMENTS:
        for take in (1, 2):
            csv = pd.read_csv(SHIPPED / f"{movement}_{take}.csv")
            truth = pd.read_csv(SHIPPED / f"{movement}_{take}.truth.csv")
            assert list(truth.columns) == ["time", *TRUTH_COLUMNS]
            np.testing.assert_array_equal(truth["time"], csv["time"])
            duration = csv["time"].iloc[-1]
            assert 6.0 <= duration <= 10.0
            q = truth[list(TRUTH_COLUMNS)].to_numpy()
            ranges = np.ptp(q, axis=0)
            primary = TRUTH_COLUMNS.index(f"{PRIMARY[movement]}_deg")
            assert ranges.argmax() == primary and ranges[primary] > 60.0
            others = np.delete(ranges[:4], primary) if primary < 4 else ranges[:4]
            assert 0.5 < others.max() < 15.0, "small co-movement of the other joints"
            assert q[:, 1].min() >= -75.5, "SAA stays away from the singular -90°"
            # ~1 s static pose at the start and at the end
            for part in (truth.iloc[:85], truth.iloc[-85:]):
                assert np.ptp(part[list(TRUTH_COLUMNS)].to_numpy(), axis=0).max() < 1e-6
            lo, hi = arm.JOINT_RANGE_DEG[PRIMARY[movement]]
            assert lo <= q[:, primary].min() and q[:, primary].max() <= hi
    rotation = pd.read_csv(SHIPPED / "shoulder_rotation_1.truth.csv")
    assert rotation["EFE_deg"].between(80, 100).all(), "elbow at ~90° while rotating the shoulder"


def test_takes_rest_in_the_declared_calibration_pose():
    """subject.yaml declares one pose (and the elbow-at-90° one of shoulder_rotation); every take's
    static start and end are within 1° per joint of it, and the takes do differ a little."""
    spec = load_subject(SHIPPED)
    assert set(spec.calibration_pose) == set(arm.MEASURED_JOINTS)
    assert set(spec.calibration_pose_overrides) == {"shoulder_rotation"}
    starts = []
    for movement in MOVEMENTS:
        declared = np.array([spec.pose_for(movement)[j] for j in arm.MEASURED_JOINTS])
        for take in (1, 2):
            q = pd.read_csv(SHIPPED / f"{movement}_{take}.truth.csv")[list(TRUTH_COLUMNS)].to_numpy()
            for rest in (q[0], q[-1]):
                assert np.abs(rest - declared).max() <= 1.0 + 1e-3, (movement, take, rest - declared)
            starts.append(q[0] - declared)
    assert np.std(starts, axis=0).min() > 0.1, "each take retakes the pose, not exactly the same"


def test_gyro_integrates_to_the_true_orientation(noiseless):
    """Each step of the true orientation equals the rotation of the (trapezoidal) gyro rate; the sum
    of the per-step errors bounds the drift of integrating the whole take."""
    for movement, rec in noiseless["recs"].items():
        dt = rec.t[1] - rec.t[0]
        for sid, r_true in rec.orientation.items():
            w = rec.signals[sid]["gyr"]
            true_steps = r_true[:-1].inv() * r_true[1:]
            gyro_steps = Rotation.from_rotvec(0.5 * (w[1:] + w[:-1]) * dt)
            drift_bound = np.sum((gyro_steps.inv() * true_steps).magnitude())
            assert np.rad2deg(drift_bound) < 0.1, (movement, sid)
            assert np.rad2deg(np.sum(true_steps.magnitude())) > 2.0  # and the sensor did turn (torso: sway)


def test_specific_force_and_field_are_in_the_sensor_frame(noiseless):
    cfg = noiseless["cfg"]
    incl = np.deg2rad(cfg.inclination_deg)
    field = cfg.field_uT * np.array([np.cos(incl), 0.0, -np.sin(incl)])
    for rec in noiseless["recs"].values():
        for sid, r in rec.orientation.items():
            still = slice(0, 50)  # the static start: specific force = gravity, pointing up
            expected = r[still].inv().apply([0.0, 0.0, GRAVITY])
            np.testing.assert_allclose(rec.signals[sid]["acc"][still], expected, atol=0.05)
            np.testing.assert_allclose(rec.signals[sid]["mag"], r.inv().apply(field), atol=1e-9)


def test_linear_acceleration_appears_during_movement(noiseless):
    """Moving, the forearm sensor's specific force departs from g: centripetal + tangential terms."""
    rec = noiseless["recs"]["elbow_flexion"]
    dev = np.abs(np.linalg.norm(rec.signals["imu3"]["acc"], axis=1) - GRAVITY)
    assert dev[:80].max() < 0.05 and dev.max() > 0.5


def test_truth_angles_match_the_segment_orientations(noiseless):
    cfg, errors = noiseless["cfg"], noiseless["errors"]
    for rec in noiseless["recs"].values():
        seg = {
            s.segment: rec.orientation[s.id] * (s.mounting_rotation * errors[s.id].misalignment).inv() for s in cfg.sensors
        }
        q = arm.joint_angles(seg["torso"].inv() * seg["upper_arm"], seg["torso"].inv() * seg["forearm"])
        np.testing.assert_allclose(np.rad2deg(q[:, :5]), rec.q_deg, atol=1e-6)


def test_sensor_errors_are_realistic():
    cfg = GeneratorConfig()
    errors = draw_sensor_errors(cfg.sensors, cfg.noise, np.random.default_rng(0))
    for e in errors.values():
        assert np.all((np.abs(np.rad2deg(e.gyr_bias)) >= 0.5) & (np.abs(np.rad2deg(e.gyr_bias)) <= 1.0))
        assert 3.0 <= np.rad2deg(e.misalignment.magnitude()) <= 8.0


def test_subject_yaml_gives_the_nominal_mounting_only():
    spec = load_subject(SHIPPED)
    cfg = GeneratorConfig()
    for s, v in zip(spec.sensors, cfg.sensors):
        w, x, y, z = s.mounting_wxyz
        nominal = Rotation.from_quat([x, y, z, w])
        assert (nominal.inv() * v.mounting_rotation).magnitude() < 1e-5


def test_shipped_static_gyro_shows_the_bias():
    """At rest the gyro reads its constant bias, 0.5-1 °/s per axis, plus white noise and the torso's
    slow sway (up to ~1 °/s, of random phase: it averages out over the 16 static windows)."""
    csvs = [pd.read_csv(SHIPPED / f"{m}_{take}.csv") for m in MOVEMENTS for take in (1, 2)]
    for sid, to_deg in (("imu1", 1.0), ("imu2", np.rad2deg(1.0)), ("imu3", np.rad2deg(1.0))):
        windows = [csv[[f"{sid}_gyr_{a}" for a in "xyz"]].to_numpy()[part] * to_deg for csv in csvs for part in (slice(0, 80), slice(-80, None))]
        bias = np.abs(np.mean([w.mean(axis=0) for w in windows], axis=0))
        assert np.all((bias > 0.3) & (bias < 1.3)), (sid, bias)
        assert 0.1 < np.mean([w.std(axis=0).mean() for w in windows]) < 0.5  # ~0.23 °/s white noise (+ a little sway)


def test_generated_subject_ingests(tmp_path):
    spec = generate_subject(tmp_path / "virtual_02", seed=2, cfg=GeneratorConfig(takes=1, sample_rate_hz=50.0, with_mag=False))
    table, meta = ingest_subject(spec.directory, INGEST)
    assert meta["subject"] == "virtual_02" and meta["sample_rate_hz"] == 50.0
    assert table["recording"].nunique() == 4
    assert not any("_mag_" in c for c in table.columns)
