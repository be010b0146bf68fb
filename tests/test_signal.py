"""The shared estimators (``pipeline.signal``) on synthetic signals whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.signal import band_power, power_reduction, tremor_power_reduction, voluntary_deviation_deg

FS = 40.0
T = np.arange(300) / FS  # 7.5 s, an episode's length


def _sine(f_hz: float, amp: float = 1.0, phase: float = 0.0) -> np.ndarray:
    return amp * np.sin(2 * np.pi * f_hz * T + phase)


def test_halved_sinusoid_removes_75_percent_of_power_minus_6_02_db():
    free = np.stack([_sine(5.0), _sine(9.0, 0.3)], axis=1)
    ctrl = 0.5 * free
    pct, db = tremor_power_reduction(ctrl, free, FS)
    np.testing.assert_allclose(pct, [75.0, 75.0], atol=1e-9)
    np.testing.assert_allclose(db, [-6.0206, -6.0206], atol=1e-4)


def test_power_reduction_ignores_slow_voluntary_drift_outside_the_band():
    drift = np.radians(30) * np.sin(2 * np.pi * 0.2 * T)  # a voluntary movement, 0.2 Hz
    free = drift + _sine(5.0, 0.05)
    ctrl = drift + _sine(5.0, 0.005)
    pct, db = tremor_power_reduction(ctrl[:, None], free[:, None], FS)
    assert pct[0] == pytest.approx(99.0, abs=0.5)
    assert db[0] == pytest.approx(-20.0, abs=0.5)


def test_amplified_tremor_gives_negative_reduction_and_positive_db():
    pct, db = tremor_power_reduction(_sine(6.0, 2.0)[:, None], _sine(6.0)[:, None], FS)
    assert pct[0] == pytest.approx(-300.0, abs=1e-6) and db[0] == pytest.approx(6.0206, abs=1e-4)


def test_power_reduction_is_nan_without_free_tremor():
    pct, db = power_reduction(np.array([1.0]), np.array([0.0]))
    assert np.isnan(pct[0]) and np.isnan(db[0])


def test_band_power_of_a_sinusoid_is_half_its_squared_amplitude():
    assert band_power(_sine(5.0, 2.0), FS) == pytest.approx(2.0, rel=0.02)
    assert band_power(_sine(1.0, 2.0), FS) < 0.02  # outside 3–13 Hz


def test_voluntary_deviation_sees_a_constant_offset_but_not_the_tremor():
    offset = np.radians(2.0)
    dev = np.stack([offset + _sine(6.0, 0.05), _sine(6.0, 0.05)], axis=1)
    got = voluntary_deviation_deg(dev, FS)
    assert got[0] == pytest.approx(2.0, abs=0.1)
    assert got[1] < 0.1


def test_band_power_rejects_a_too_short_episode():
    with pytest.raises(ValueError, match="at least 8 samples"):
        band_power(np.zeros(3), FS)
