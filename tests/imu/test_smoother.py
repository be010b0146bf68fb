"""The RTS smoother over the error-state EKF: better than the causal filter, continuous, same end."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.imu.ekf import OrientationEKF
from pipeline.imu.fusion import fuse_recording
from tests.imu.test_ekf import CFG, RATE, errors_deg, simulate, spinning

RTS = dataclasses.replace(CFG, smoother="rts")
CAUSAL = dataclasses.replace(CFG, smoother="none")


@pytest.fixture(scope="module")
def biased_spin():
    truth = spinning(40.0)
    acc, gyr, mag = simulate(truth, gyr_bias=(0.02, -0.015, 0.01), seed=3)
    return truth, acc, gyr, mag


@pytest.mark.parametrize("magnetometer", [False, True])
def test_smoothing_beats_the_causal_filter(biased_spin, magnetometer):
    truth, acc, gyr, mag = biased_spin
    m = mag if magnetometer else None
    q_rts, _, _ = fuse_recording(acc, gyr, m, RATE, dataclasses.replace(RTS, use_magnetometer=magnetometer))
    q_causal, _, _ = fuse_recording(acc, gyr, m, RATE, dataclasses.replace(CAUSAL, use_magnetometer=magnetometer))
    key = "total" if magnetometer else "inclination"
    rms = {name: np.sqrt(np.mean(errors_deg(q, truth)[key] ** 2)) for name, q in (("rts", q_rts), ("causal", q_causal))}
    assert rms["rts"] < 0.7 * rms["causal"], rms


def test_the_end_of_the_recording_is_the_filters(biased_spin):
    truth, acc, gyr, mag = biased_spin
    q_rts, b_rts, _ = fuse_recording(acc, gyr, mag, RATE, RTS)
    q_causal, b_causal, _ = fuse_recording(acc, gyr, mag, RATE, CAUSAL)
    np.testing.assert_allclose(q_rts[-1], q_causal[-1], atol=1e-9)
    np.testing.assert_allclose(b_rts[-1], b_causal[-1], atol=1e-9)


def test_smoothed_bias_is_known_from_the_start(biased_spin):
    truth, acc, gyr, mag = biased_spin
    _, b_rts, _ = fuse_recording(acc, gyr, mag, RATE, RTS)
    _, b_causal, _ = fuse_recording(acc, gyr, mag, RATE, CAUSAL)
    true = np.array([0.02, -0.015, 0.01])
    early = slice(0, int(5 * RATE))
    assert np.abs(b_rts[early] - true).mean() < 0.5 * np.abs(b_causal[early] - true).mean()


def test_smoothed_orientation_has_no_jumps_at_corrections(biased_spin):
    """Between consecutive samples the smoothed orientation turns by the gyro's rate (less the
    smoothed bias) — the causal filter jumps at every correction."""
    truth, acc, gyr, mag = biased_spin
    jumps = {}
    for name, cfg in (("rts", RTS), ("causal", CAUSAL)):
        q, b, _ = fuse_recording(acc, gyr, mag, RATE, cfg)
        r = Rotation.from_quat(q[:, [1, 2, 3, 0]])
        step = (r[:-1].inv() * r[1:]).as_rotvec()  # body frame
        expected = (gyr[1:] - b[1:]) / RATE
        jumps[name] = np.degrees(np.linalg.norm(step - expected, axis=1))
    # The smoothed path meets every smoothed knot (a step not taken by the gyro would show here:
    # ~1e-3 deg per knot on this recording); the causal filter's corrections are ~0.05 deg.
    assert jumps["rts"].max() < 5e-4
    assert jumps["causal"].max() > 100 * jumps["rts"].max()


def test_smoothed_std_is_not_larger_than_the_filters(biased_spin):
    truth, acc, gyr, mag = biased_spin
    _, _, s_rts = fuse_recording(acc, gyr, mag, RATE, RTS)
    _, _, s_causal = fuse_recording(acc, gyr, mag, RATE, CAUSAL)
    assert (s_rts <= s_causal + 1e-9).all()
    assert s_rts[: int(5 * RATE)].mean() < 0.8 * s_causal[: int(5 * RATE)].mean()


def test_knots_are_recorded_only_when_asked():
    assert OrientationEKF(CAUSAL, RATE).knots is None
    ekf = OrientationEKF(RTS, RATE, record_knots=True)
    for _ in range(10):
        ekf.step([0.0, 0.0, 0.0], [0.0, 0.0, 9.81])
    assert [k.index for k in ekf.knots] == [-1, 3, 7]


def test_unknown_smoother_is_rejected():
    assert any("smoother" in p for p in dataclasses.replace(CFG, smoother="ukf").validate())
    with pytest.raises(ValueError, match="smoother"):
        OrientationEKF(dataclasses.replace(CFG, smoother="ukf"), RATE)
