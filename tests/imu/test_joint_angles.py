"""Joint angles from segment orientations (pipeline.arm conventions) and resampling to the sim rate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.arm import JOINT_RANGE_DEG, segment_rotations
from pipeline.imu.joint_angles import arm_angles, continuous_shoulder_angles, segment_in_earth
from pipeline.imu.resample import lowpass, resample, step_times


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    q = np.zeros((n, 7))
    for i, j in enumerate(("SFE", "SAA", "SEIR", "EFE", "FPS")):
        lo, hi = JOINT_RANGE_DEG[j]
        if j == "SAA":
            lo = max(lo, -80.0)  # keep away from the Euler singularity at |SAA| = 90°
        q[:, i] = np.deg2rad(rng.uniform(lo, hi, n))
    return q


def test_arm_angles_invert_the_arm_model_within_the_joint_ranges():
    q = _random_q(np.random.default_rng(0), 500)
    r_tu, r_tf = segment_rotations(q)
    r_et = Rotation.from_euler("z", 0.7)  # any torso orientation: angles are relative to it
    got = arm_angles(Rotation.concatenate([r_et] * len(q)), r_et * r_tu, r_et * r_tf)
    # Samples are independent here; wrap before comparing (continuity unwrapping spans them).
    np.testing.assert_allclose(np.angle(np.exp(1j * (got - q[:, :5]))), 0.0, atol=1e-9)


def test_abduction_beyond_ninety_degrees_stays_on_the_anatomical_branch():
    saa = np.deg2rad(np.r_[np.linspace(0.0, -80.0, 40), np.linspace(-100.0, -150.0, 30)])
    q = np.zeros((len(saa), 7))
    q[:, 1] = saa
    q[:, 0] = np.deg2rad(10.0)
    r_tu, _ = segment_rotations(q)
    got = continuous_shoulder_angles(r_tu)
    np.testing.assert_allclose(got[:, 1], saa, atol=1e-9)
    np.testing.assert_allclose(got[:, 0], np.deg2rad(10.0), atol=1e-9)
    np.testing.assert_allclose(got[:, 2], 0.0, atol=1e-9)


def test_angles_are_continuous_across_the_pi_wrap():
    sfe = np.deg2rad(np.linspace(150.0, 200.0, 60))  # beyond the range: no jump of 360°
    q = np.zeros((len(sfe), 7))
    q[:, 0] = sfe
    r_tu, _ = segment_rotations(q)
    got = continuous_shoulder_angles(r_tu)
    assert np.max(np.abs(np.diff(got[:, 0]))) < np.deg2rad(2.0)


def test_segment_in_earth_removes_the_filter_heading_and_the_mounting():
    rng = np.random.default_rng(1)
    r_eg = Rotation.random(50, random_state=2)
    r_gs = Rotation.random(random_state=3)
    psi = rng.uniform(-np.pi, np.pi, 50)
    r_es = Rotation.from_rotvec(np.outer(psi, [0.0, 0.0, 1.0])) * r_eg * r_gs
    got = segment_in_earth(r_es, r_gs, psi)
    assert np.max((got * r_eg.inv()).magnitude()) < 1e-9


def test_step_times_cover_the_recording_at_the_rate():
    t = step_times(2.0, 40.0)
    assert len(t) == 81 and t[1] == pytest.approx(0.025) and t[-1] == pytest.approx(2.0)


def test_resample_is_exact_for_a_linear_signal_and_starts_at_zero():
    t = np.arange(0.0, 3.0, 0.01) + 5.0
    x = np.c_[2.0 * t, -t]
    t_new, x_new = resample(t, x, 40.0)
    assert t_new[0] == 0.0 and np.allclose(np.diff(t_new), 0.025)
    np.testing.assert_allclose(x_new, np.c_[2.0 * (t_new + 5.0), -(t_new + 5.0)], atol=1e-9)


def test_lowpass_keeps_slow_motion_and_removes_fast_noise():
    t = np.arange(0.0, 10.0, 0.01)
    slow, fast = np.sin(2 * np.pi * 0.5 * t), 0.5 * np.sin(2 * np.pi * 30.0 * t)
    y = lowpass((slow + fast)[:, None], 100.0, 8.0)[:, 0]
    assert np.max(np.abs(y - slow)[100:-100]) < 0.01
    np.testing.assert_array_equal(lowpass(fast[:, None], 100.0, 0.0)[:, 0], fast)
