"""Sensor-to-segment calibration: static windows, gravity tilt, functional forward, heading."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from . import _arm_motion as am
from pipeline.config import from_conf
from pipeline.imu.calibration import (
    CalibrationConfig,
    align_tilt,
    axial_angle,
    heading,
    heading_track,
    pose_rotations,
    static_window,
)
from pipeline.imu.reference import Recording, SensorStream, calibrate_subject, recording_joint_angles

CALIB = from_conf(CalibrationConfig, "reference.calibration")  # conf/reference as shipped


def test_static_window_takes_the_still_run_at_each_end_capped():
    still = np.r_[np.ones(30, bool), np.zeros(50, bool), np.ones(20, bool)]
    assert static_window(still, 100.0, 1.0) == slice(0, 30)
    assert static_window(still, 100.0, 0.1) == slice(0, 10)
    assert static_window(still, 100.0, 1.0, from_end=True) == slice(80, 100)


def test_static_window_is_empty_when_the_recording_starts_moving():
    still = np.r_[np.zeros(5, bool), np.ones(50, bool)]
    w = static_window(still, 100.0, 1.0)
    assert w.stop - w.start == 0


def test_align_tilt_maps_measured_up_onto_segment_up_by_the_smallest_turn():
    rng = np.random.default_rng(1)
    nominal = Rotation.random(random_state=2)
    up_s = rng.normal(size=3)
    up_s /= np.linalg.norm(up_s)
    up_g = np.array([0.0, 0.0, 1.0])
    r = align_tilt(nominal, up_s, up_g)
    np.testing.assert_allclose(r.apply(up_s), up_g, atol=1e-12)
    expected = np.arccos(np.clip(nominal.apply(up_s) @ up_g, -1, 1))
    assert (r * nominal.inv()).magnitude() == pytest.approx(expected)


def _flexion_rates(eps: float) -> tuple[np.ndarray, np.ndarray]:
    t, q = am.joint_trajectory("shoulder_flexion")
    r_tu, _ = am.segment_rotations(q)
    w = am.gyro(r_tu, 1.0 / am.RATE_HZ)  # upper-arm rate in U; for pure flexion also the torso frame
    w = Rotation.from_rotvec([0.0, 0.0, -eps]).apply(w)  # what a frame turned by eps would see
    return w, np.tile([0.0, -1.0, 0.0], (len(w), 1))


@pytest.mark.parametrize("eps_deg", [-20.0, -3.0, 0.0, 7.5])
def test_axial_angle_recovers_the_turn_about_up(eps_deg):
    w, axes = _flexion_rates(np.deg2rad(eps_deg))
    got = axial_angle(w, axes, np.array([0.0, 0.0, 1.0]))
    assert np.rad2deg(got) == pytest.approx(eps_deg, abs=0.05)


def test_axial_angle_without_prior_takes_the_sign_of_positive_motion():
    w, axes = _flexion_rates(np.deg2rad(150.0))
    got = axial_angle(w, axes, np.array([0.0, 0.0, 1.0]), prefer_small=False, dt=0.01)
    assert np.rad2deg(got) == pytest.approx(150.0, abs=0.05)
    clipped = axial_angle(w, axes, np.array([0.0, 0.0, 1.0]), max_deg=30.0)
    assert abs(np.rad2deg(clipped)) <= 30.0 + 1e-9  # 150° is -30° modulo the 180° ambiguity


def test_heading_recovers_the_filter_yaw_of_a_known_pose():
    pose = pose_rotations({"SFE": 10.0, "SAA": -8.0, "SEIR": 5.0, "EFE": 40.0})
    for seg in ("torso", "upper_arm", "forearm"):
        r = Rotation.from_euler("z", 2.1) * pose[seg]
        assert heading(r, pose[seg]) == pytest.approx(2.1)


def test_heading_track_is_the_line_through_both_windows_and_takes_the_short_way():
    t = np.array([0.0, 0.5, 5.0, 9.5, 10.0])
    psi = heading_track(t, 0.5, np.pi - 0.1, 9.5, -np.pi + 0.1)
    np.testing.assert_allclose(np.diff(psi), 0.2 * np.diff(t) / 9.0)
    np.testing.assert_allclose(heading_track(t, 0.5, 1.0, None, None), 1.0)


def _recordings(r_gs, shared, rng, drift=0.0, drift_from="start"):
    imu, ori, truth = am.subject_tables(rng, r_gs, shared, drift, drift_from=drift_from)
    recs = []
    for name, (t, q) in truth.items():
        sel = ori.recording == name
        sensors = {
            s: SensorStream(
                Rotation.from_quat(ori.loc[sel, [f"{s}_q{a}" for a in "wxyz"]].to_numpy(), scalar_first=True),
                imu.loc[sel, [f"{s}_gyr_{a}" for a in "xyz"]].to_numpy(),
            )
            for s in r_gs
        }
        pose = pose_rotations({})
        recs.append(Recording(name, name.rsplit("_", 1)[0], 1, t, am.RATE_HZ, sensors, {s: pose[s] for s in r_gs}))
    return recs, truth


def _worst_rmse(recs, truth, cfg, mode, magnetometer, segments=("torso", "upper_arm", "forearm")):
    calib = calibrate_subject(recs, {s: am.NOMINAL[s] for s in segments}, magnetometer, mode, cfg)
    worst = 0.0
    for r in recs:
        err = np.rad2deg(recording_joint_angles(r, calib, cfg)) - truth[r.name][1]
        worst = max(worst, float(np.sqrt((err**2).mean(axis=0)).max()))
    return worst


@pytest.mark.parametrize("order", [("torso", "upper_arm", "forearm"), ("upper_arm", "forearm", "torso"),
                                   ("forearm", "torso", "upper_arm")])
def test_the_calibration_lists_the_sensors_in_the_recordings_order(order):
    """The reference table's metadata is reproducible: its sensors follow the recordings' order, not
    a set's (which changes with the interpreter's string hashing)."""
    rng = np.random.default_rng(3)
    r_gs = am.misaligned(rng, 8.0)
    recs, _ = _recordings({s: r_gs[s] for s in order}, True, rng)
    calib = calibrate_subject(recs, {s: am.NOMINAL[s] for s in order}, True, "magnetometer", CALIB)
    assert list(calib.sensors) == list(order)


@pytest.mark.parametrize("shared, mode", [(True, "magnetometer"), (False, "static_pose")])
def test_calibration_removes_misalignment_and_filter_heading(shared, mode):
    rng = np.random.default_rng(3)
    recs, truth = _recordings(am.misaligned(rng, 8.0), shared, rng)
    assert _worst_rmse(recs, truth, CALIB, mode, shared) < 0.05


@pytest.mark.parametrize("shared, mode", [(True, "magnetometer"), (False, "static_pose")])
def test_without_functional_forward_the_misalignment_shows(shared, mode):
    rng = np.random.default_rng(3)
    recs, truth = _recordings(am.misaligned(rng, 8.0), shared, rng)
    assert _worst_rmse(recs, truth, replace(CALIB, functional=False), mode, shared) > 0.5


@pytest.mark.parametrize(
    "shared, mode, drift_from",
    [(True, "magnetometer", "middle"), (False, "static_pose", "start"), (False, "static_pose", "middle")],
)
def test_drift_correction_removes_a_linear_heading_drift(shared, mode, drift_from):
    """static_pose finds each sensor's heading at both ends, whatever the drift; with a magnetometer
    the filter's heading error has no preferred end, so the correction splits it between them."""
    rng = np.random.default_rng(4)
    recs, truth = _recordings(am.misaligned(rng, 5.0), shared, rng, drift=0.5, drift_from=drift_from)
    assert _worst_rmse(recs, truth, CALIB, mode, shared) < 0.05
    assert _worst_rmse(recs, truth, replace(CALIB, drift_correction=False), mode, shared) > 0.3


def test_without_torso_sensor_the_torso_is_taken_upright_and_still():
    rng = np.random.default_rng(5)
    segs = ("upper_arm", "forearm")
    recs, truth = _recordings(am.misaligned(rng, 6.0, segs), False, rng)
    assert _worst_rmse(recs, truth, CALIB, "static_pose", False, segs) < 0.05


@pytest.mark.parametrize("shared, mode", [(True, "magnetometer"), (False, "static_pose")])
def test_a_declared_calibration_pose_other_than_zero_is_honoured(shared, mode):
    rng = np.random.default_rng(6)
    r_gs = am.misaligned(rng, 6.0)
    offset = np.deg2rad([0.0, -10.0, 5.0, 30.0, 8.0, 0.0, 0.0])  # the rest pose of every take
    declared = pose_rotations({"SAA": -10.0, "SEIR": 5.0, "EFE": 30.0, "FPS": 8.0})
    zero = pose_rotations({})
    results = {}
    for label, pose in (("declared", declared), ("zero", zero)):
        recs, truth = [], {}
        for movement in am.MOVEMENTS:
            t, q = am.joint_trajectory(movement)
            q = q + offset
            heading = {s: rng.uniform(-np.pi, np.pi) for s in r_gs}
            if shared:
                heading = dict.fromkeys(r_gs, heading["torso"])
            r_es = am.sensor_orientations(q, r_gs, heading)
            sensors = {s: SensorStream(r_es[s], am.gyro(r_es[s], 1.0 / am.RATE_HZ)) for s in r_gs}
            recs.append(Recording(movement, movement, 1, t, am.RATE_HZ, sensors, pose))
            truth[movement] = (t, np.rad2deg(q[:, :5]))
        results[label] = _worst_rmse(recs, truth, CALIB, mode, shared)
    assert results["declared"] < 0.05
    assert results["zero"] > 1.0


def test_a_take_not_started_in_the_pose_is_left_out_and_then_measured(caplog):
    rng = np.random.default_rng(8)
    r_gs = am.misaligned(rng, 6.0)
    zero = pose_rotations({})
    recs, truth = [], {}
    for movement in am.MOVEMENTS:
        t, q = am.joint_trajectory(movement)
        if movement == "shoulder_rotation":
            q = q + np.deg2rad([0.0, 0.0, 0.0, 60.0, 0.0, 0.0, 0.0])  # elbow bent at rest, declared straight
        r_es = am.sensor_orientations(q, r_gs, dict.fromkeys(r_gs, rng.uniform(-np.pi, np.pi)))
        sensors = {s: SensorStream(r_es[s], am.gyro(r_es[s], 1.0 / am.RATE_HZ)) for s in r_gs}
        recs.append(Recording(movement, movement, 1, t, am.RATE_HZ, sensors, zero))
        truth[movement] = (t, np.rad2deg(q[:, :5]))
    assert _worst_rmse(recs, truth, CALIB, "magnetometer", True) < 0.05
    assert "shoulder_rotation" in caplog.text and "left out" in caplog.text
    assert _worst_rmse(recs, truth, replace(CALIB, outlier_deg=90.0), "magnetometer", True) > 5.0


def test_heading_mode_follows_the_magnetometer_and_needs_a_torso():
    from pipeline.imu.reference import resolve_heading_mode

    arm_only, full = {"upper_arm", "forearm"}, {"torso", "upper_arm", "forearm"}
    assert resolve_heading_mode("auto", True, full) == "magnetometer"
    assert resolve_heading_mode("auto", False, full) == "static_pose"
    assert resolve_heading_mode("auto", True, arm_only) == "static_pose"
    assert resolve_heading_mode("magnetometer", True, arm_only) == "static_pose"
    assert resolve_heading_mode("static_pose", True, full) == "static_pose"
