"""The orientation EKF on synthetic sensors with known truth, and on a slice of BROAD."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.config import from_conf
from pipeline.imu.ekf import GRAVITY, FusionConfig, OrientationEKF, detect_rest
from pipeline.imu.fusion import fuse_recording, orientation_errors

RATE = 100.0
FIELD_ENU = np.array([0.0, 20.0, -45.0])  # µT: north and down, dip ~66°
CFG = from_conf(FusionConfig, "fusion")  # conf/fusion as shipped


def simulate(truth: Rotation, gyr_bias=(0.0, 0.0, 0.0), lin_acc_earth=None, field=FIELD_ENU, seed=0):
    """Sensor readings for true orientations ``truth`` (sensor → ENU) sampled at RATE."""
    rng = np.random.default_rng(seed)
    n = len(truth)
    # body rate from consecutive orientations: R_{k+1} = R_k · Exp(ω dt)
    steps = (truth[:-1].inv() * truth[1:]).as_rotvec() * RATE
    gyr = np.vstack([steps, steps[-1:]]) + np.asarray(gyr_bias) + rng.normal(0, 0.002, (n, 3))
    f_earth = np.tile([0.0, 0.0, GRAVITY], (n, 1)) + (0.0 if lin_acc_earth is None else lin_acc_earth)
    acc = truth.inv().apply(f_earth) + rng.normal(0, 0.03, (n, 3))
    mag = truth.inv().apply(np.tile(field, (n, 1))) + rng.normal(0, 0.3, (n, 3))
    return acc, gyr, mag


def quats(r: Rotation) -> np.ndarray:
    return r.as_quat()[:, [3, 0, 1, 2]]


def errors_deg(q_est: np.ndarray, truth: Rotation) -> dict[str, np.ndarray]:
    return {k: np.degrees(v) for k, v in orientation_errors(q_est, quats(truth)).items()}


def still(rot: Rotation, seconds: float) -> Rotation:
    return Rotation.from_quat(np.tile(rot.as_quat(), (int(seconds * RATE), 1)))


def spinning(seconds: float, rate=(0.0, 0.0, 0.6), tilt_deg=(25.0, -15.0)) -> Rotation:
    """Tilted sensor turning about earth z at ``rate[2]`` rad/s (and wobbling about x, y)."""
    t = np.arange(int(seconds * RATE)) / RATE
    wobble = Rotation.from_euler("xy", np.deg2rad(tilt_deg)[None] * np.stack([np.cos(0.3 * t), np.sin(0.2 * t)], 1))
    return Rotation.from_euler("z", rate[2] * t[:, None]) * wobble


def test_quaternion_convention_sensor_to_earth():
    """A sensor lying on its side (sensor y up) is reported as the rotation taking sensor y to earth z."""
    truth = still(Rotation.from_euler("x", 90, degrees=True), 2.0)  # sensor y → earth z
    acc, gyr, mag = simulate(truth)
    q, _, _ = fuse_recording(acc, gyr, mag, RATE, CFG)
    r = Rotation.from_quat(q[-1, [1, 2, 3, 0]])
    np.testing.assert_allclose(r.apply([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=0.01)
    np.testing.assert_allclose(r.apply([1.0, 0.0, 0.0]), [1.0, 0.0, 0.0], atol=0.03)  # east from the field
    assert errors_deg(q, truth)["total"][-1] < 2.0


def test_static_sensor_converges_to_gravity():
    """A still sensor bumped while the filter starts (first 0.3 s: 2 m/s² sideways, so it starts
    ~11° off) converges onto gravity, and its covariance shrinks: the force's low-pass starts as
    the running mean of the samples so far, so the bump is one short part of it."""
    truth = still(Rotation.from_euler("xy", [30, -20], degrees=True), 40.0)
    lin = np.zeros((len(truth), 3))
    lin[: int(0.3 * RATE), 1] = 2.0
    acc, gyr, _ = simulate(truth, gyr_bias=(0.005, -0.004, 0.003), lin_acc_earth=lin)
    ekf = OrientationEKF(CFG, RATE)
    incl = []
    for g, a, r in zip(gyr, acc, detect_rest(gyr, acc, RATE, CFG)):
        ekf.step(g, a, rest=bool(r))
        incl.append(errors_deg(ekf.quat[None], truth[:1])["inclination"][0])
    assert incl[0] > 10.0
    # The parameter set is tuned for the smoothed output on BROAD (low gyro noise): the causal
    # filter's pull back from a bumped start takes tens of seconds.
    assert max(incl[-100:]) < 0.6 and max(incl[-100:]) < 0.7 * incl[int(20 * RATE)]
    assert np.all(ekf.std[:2] < np.radians(1.0))


def test_rest_detector_fires_at_rest_only():
    """Rest is found in still phases once they have lasted rest_time; not while the sensor turns,
    not in a slow steady turn (5 °/s: smooth, but faster than any bias), and not while it is shaken
    in place (linear acceleration, no rotation)."""
    t_still, t_turn = 10.0, 10.0
    r0 = Rotation.from_euler("xy", [20, -10], degrees=True)
    t = np.arange(int(t_turn * RATE)) / RATE
    turn = Rotation.from_euler("zx", np.stack([0.6 * t, 0.3 * np.sin(0.5 * t)], 1)) * r0
    slow = Rotation.from_euler("z", 0.087 * t[:, None]) * turn[-1]  # 5 °/s
    truth = Rotation.concatenate([still(r0, t_still), turn, still(turn[-1], t_still), slow, still(slow[-1], t_still)])
    n = int(t_still * RATE)
    lin = np.zeros((len(truth), 3))
    shake = slice(len(truth) - n // 2, len(truth))  # the second half of the last still phase
    lin[shake, 0] = 3.0 * np.sin(2 * np.pi * 2.0 * np.arange(n // 2) / RATE)
    acc, gyr, _ = simulate(truth, gyr_bias=(0.01, -0.012, 0.008), lin_acc_earth=lin)
    rest = detect_rest(gyr, acc, RATE, CFG)
    phases = np.cumsum([0, n, int(t_turn * RATE), n, int(t_turn * RATE), n])
    first, turning, second, slow_turn, last = (rest[a:b] for a, b in zip(phases[:-1], phases[1:]))
    settle = int((CFG.rest_time + 2.5) * RATE)  # rest_time of steady samples, after the low-passed gyro has settled
    assert not first[: int(CFG.rest_time * RATE) - 1].any()  # not before rest_time has passed
    # (a phase's last sample carries the gyro step into the next phase)
    assert first[settle:-1].all() and second[settle:-1].all() and last[settle : n // 2].all()
    assert not turning.any() and not slow_turn.any() and not rest[shake][int(0.1 * RATE) :].any()


def test_bias_converges_in_motion_without_rest():
    """With no rest phase at all (the sensor always turning, 6-D), the gyro bias is still found from
    gravity alone: the horizontal components at once, all three as the sensor's axes tumble."""
    bias = np.array([0.012, -0.015, 0.009])  # rad/s
    t = np.arange(int(150 * RATE)) / RATE
    truth = Rotation.from_euler("zxy", np.stack([0.5 * t, 0.6 * np.sin(0.23 * t), 0.6 * np.sin(0.31 * t + 1.0)], 1))
    acc, gyr, _ = simulate(truth, gyr_bias=bias)
    assert not detect_rest(gyr, acc, RATE, CFG).any()
    q, b, _ = fuse_recording(acc, gyr, None, RATE, dataclasses.replace(CFG, use_magnetometer=False, smoother="none"))
    np.testing.assert_allclose(b[-1], bias, atol=0.002)
    assert np.abs(b[int(20 * RATE)] - bias).max() > np.abs(b[-1] - bias).max()  # it converges, not starts there
    assert np.sqrt(np.mean(errors_deg(q[-3000:], truth[-3000:])["inclination"] ** 2)) < 1.0


def test_gravity_is_trusted_whatever_the_force_magnitude():
    """No gate on |a|: an accelerometer reading 25 % high (12.3 m/s² at rest, beyond any plausible
    gravity gate) still levels a sensor that starts 8° off, as VQF's fixed-gain correction does."""
    truth = still(Rotation.from_euler("xy", [15, 5], degrees=True), 30.0)
    acc, gyr, _ = simulate(truth)
    acc = 1.25 * acc
    ekf = OrientationEKF(CFG, RATE)
    ekf.initialise(Rotation.from_euler("x", 8, degrees=True).apply(acc[0]))  # starts 8° off
    for g, a in zip(gyr, acc):
        ekf.step(g, a)
    assert errors_deg(ekf.quat[None], truth[:1])["inclination"][0] < 1.0


def test_gyro_bias_estimated_under_constant_rotation():
    bias = np.array([0.012, -0.015, 0.009])  # rad/s (0.5-0.9 °/s)
    truth = spinning(120.0)
    acc, gyr, mag = simulate(truth, gyr_bias=bias)
    q, b, _ = fuse_recording(acc, gyr, mag, RATE, CFG)
    np.testing.assert_allclose(b[-1], bias, atol=0.0015)
    assert np.sqrt(np.mean(errors_deg(q[-3000:], truth[-3000:])["total"] ** 2)) < 1.0
    # without the bias estimate the same gyro drifts by degrees
    no_bias = dataclasses.replace(CFG, bias_init_std=1e-9, bias_walk=1e-12)
    q0, b0, _ = fuse_recording(acc, gyr, mag, RATE, no_bias)
    assert np.abs(b0[-1]).max() < 1e-4
    assert np.sqrt(np.mean(errors_deg(q0[-3000:], truth[-3000:])["total"] ** 2)) > 2.0


def test_dynamic_acceleration_is_averaged_out():
    """Being pushed to and fro (±4 m/s² horizontally, 1 s each way, after 5 s of rest) hardly tilts
    the estimate (naive accelerometer tilt: 22°): the earth-frame low-pass averages the push out.
    The same filter with hardly any low-pass tilts twice as much, and by degrees where it also
    trusts the accelerometer more."""
    truth = still(Rotation.from_euler("x", 10, degrees=True), 30.0)
    t = np.arange(len(truth)) / RATE
    lin = np.zeros((len(truth), 3))
    lin[:, 0] = np.where((t % 5 >= 2) & (t % 5 < 3), 4.0, np.where((t % 5 >= 3) & (t % 5 < 4), -4.0, 0.0)) * (t > 5)
    acc, gyr, _ = simulate(truth, lin_acc_earth=lin)
    worst = {}
    for name, over in (("defaults", {}), ("no low-pass", {"acc_lowpass_time": 0.05}),
                       ("no low-pass, trusting", {"acc_lowpass_time": 0.05, "acc_noise": 0.003})):  # fmt: skip
        q, _, _ = fuse_recording(acc, gyr, None, RATE, dataclasses.replace(CFG, **over))
        worst[name] = errors_deg(q, truth)["inclination"].max()
    assert worst["defaults"] < 1.0, worst
    assert worst["defaults"] < 0.5 * worst["no low-pass"] and worst["no low-pass, trusting"] > 2.0, worst


def test_magnetometer_fixes_heading():
    """Started 40° off in heading, the field pulls heading onto north; 6-D keeps the offset."""
    truth = spinning(40.0, rate=(0, 0, 0.3))
    acc, gyr, mag = simulate(truth, gyr_bias=(0.0, 0.0, 0.01))
    wrong = Rotation.from_euler("z", 40, degrees=True).apply(FIELD_ENU)
    for use_mag, bound in ((True, 1.0), (False, None)):
        ekf = OrientationEKF(dataclasses.replace(CFG, use_magnetometer=use_mag, heading_init_std_deg=45.0), RATE)
        ekf.initialise(acc[0], truth[0].inv().apply(wrong))
        for g, a, m in zip(gyr, acc, mag):
            ekf.step(g, a, m)
        heading = errors_deg(ekf.quat[None], truth[-1:])["heading"][0]
        if bound:
            assert heading < bound
        else:
            assert heading > 30.0


def test_magnetic_disturbance_is_rejected():
    """A 10-s disturbance (field +60 % and turned 50°) leaves heading almost untouched."""
    truth = spinning(40.0, rate=(0, 0, 0.3))
    n = len(truth)
    field = np.tile(FIELD_ENU, (n, 1))
    disturbed = slice(int(15 * RATE), int(25 * RATE))
    field[disturbed] = 1.6 * Rotation.from_euler("z", 50, degrees=True).apply(FIELD_ENU)
    acc, gyr, _ = simulate(truth)
    mag = truth.inv().apply(field)
    q, _, _ = fuse_recording(acc, gyr, mag, RATE, CFG)
    assert errors_deg(q, truth)["heading"][disturbed].max() < 1.5
    naive = dataclasses.replace(CFG, mag_norm_gate=10.0, mag_dip_gate_deg=90.0, mag_innovation_gate_deg=180.0)
    q_naive, _, _ = fuse_recording(acc, gyr, mag, RATE, naive)
    assert errors_deg(q_naive, truth)["heading"][disturbed].max() > 10.0


def test_heading_waits_for_the_field_to_settle():
    """The tail of a disturbance can pass the gates (here: the field's norm and dip back, its
    heading still 20° off, for 2 s). With mag_undisturbed_time 2.5 s (VQF's hold) the heading
    updates resume only after it; without, the heading follows the tail (a field trusted strongly
    here, so that it shows)."""
    truth = spinning(20.0, rate=(0, 0, 0.3))
    field = np.tile(FIELD_ENU, (len(truth), 1))
    field[int(5 * RATE) : int(8 * RATE)] *= 1.6
    tail = slice(int(8 * RATE), int(10 * RATE))
    field[tail] = Rotation.from_euler("z", 20, degrees=True).apply(FIELD_ENU)
    acc, gyr, _ = simulate(truth)
    mag = truth.inv().apply(field)
    worst = {}
    for hold in (0.0, 2.5):
        cfg = dataclasses.replace(CFG, mag_noise=0.02, mag_undisturbed_time=hold, smoother="none")
        q, _, _ = fuse_recording(acc, gyr, mag, RATE, cfg)
        worst[hold] = errors_deg(q, truth)["heading"][tail].max()
    assert worst[2.5] < 1.0 and worst[0.0] > 5.0, worst


def test_invalid_config_rejected():
    with pytest.raises(ValueError, match="gyro_noise"):
        OrientationEKF(dataclasses.replace(CFG, gyro_noise=-1.0), RATE)
    with pytest.raises(ValueError, match="sample rate"):
        OrientationEKF(CFG, 0.0)
    acc, gyr, _ = simulate(still(Rotation.identity(), 1.0))
    with pytest.raises(ValueError, match="rest_filter_time"):  # its cut-off beyond the Nyquist rate
        fuse_recording(acc, gyr, None, RATE, dataclasses.replace(CFG, rest_filter_time=0.004))


def test_broad_slice_inclination(broad_dir):
    """The first 80 s of BROAD trial 02 (rest, then slow rotation): inclination RMSE below 1.5°."""
    from scipy.io import loadmat

    d = loadmat(broad_dir / "02_undisturbed_slow_rotation_B.mat")
    rate = float(np.squeeze(d["sampling_rate"]))
    n = int(80 * rate)
    q, _, _ = fuse_recording(d["imu_acc"][:n], d["imu_gyr"][:n], None, rate, dataclasses.replace(CFG, use_magnetometer=False))
    q_opt = d["opt_quat"][:n]
    mask = (d["movement"].ravel()[:n] == 1) & np.isfinite(q_opt).all(1)
    assert mask.sum() > 20 * rate
    incl = np.degrees(orientation_errors(q[mask], q_opt[mask])["inclination"])
    assert np.sqrt(np.mean(incl**2)) < 1.5
