"""Tremor torque: two harmonics + a little noise, peak-normalised, per-axis scaled, mask-independent draws."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import periodogram

from pipeline.arm import JOINTS
from pipeline.sim.randomisation import RandomisationConfig, sample_episode_params
from tests.shipped import MAX_TREMOR_TORQUE, NOMINAL, PHYSICS, shipped_config
from pipeline.sim.tremor import TremorConfig, TremorGenerator, TremorParams, axis_mask

DT = 0.025


def _params(f1=5.0, f2=10.0, amplitude=0.5, seed=0) -> TremorParams:
    rng = np.random.default_rng(seed)
    return TremorParams(
        f1,
        f2,
        amplitude,
        a1_db=rng.uniform(-5, 0, 7),
        a2_db=rng.uniform(-20, -10, 7),
        phase1=rng.uniform(0, 2 * np.pi, 7),
        phase2=rng.uniform(0, 2 * np.pi, 7),
    )


def _band_fraction(x: np.ndarray, f1: float, f2: float) -> float:
    f, p = periodogram(x, fs=1 / DT, window="hann", detrend=False)
    band = (np.abs(f - f1) <= 0.5) | (np.abs(f - f2) <= 0.5)
    return p[band].sum() / p.sum()


@pytest.mark.parametrize("which", ["train", "test"])
def test_at_least_90_percent_of_power_lies_within_half_a_hertz_of_the_harmonics(which):
    ranges = getattr(shipped_config(RandomisationConfig), which)
    gen = TremorGenerator(PHYSICS.tremor)
    mask = np.ones(7, dtype=bool)
    for seed in range(20):
        rng = np.random.default_rng(seed)
        params = sample_episode_params(rng, ranges, 7, NOMINAL).tremor
        n_steps = int(rng.integers(230, 351))  # an episode's length (docs/model.md §4)
        tau = gen.episode(rng, n_steps, DT, mask, params)
        for axis in range(7):
            assert _band_fraction(tau[:, axis], params.f1, params.f2) >= 0.9, (seed, JOINTS[axis])


def test_white_noise_would_fail_the_band_power_check():
    """The check can fail: a randomly sign-flipped signal (the authors' flaw, docs/model.md §8.2) does."""
    rng = np.random.default_rng(0)
    tau = TremorGenerator(PHYSICS.tremor).episode(rng, 300, DT, axis_mask("EFE"), _params())[:, JOINTS.index("EFE")]
    assert _band_fraction(tau * rng.choice([-1.0, 1.0], size=tau.shape), 5.0, 10.0) < 0.5


def test_peak_is_amplitude_times_axis_max_torque_and_unmasked_axes_are_zero():
    mask = axis_mask("SFE-SAA-SEIR-EFE")
    tau = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(1), 300, DT, mask, _params(amplitude=0.7))
    peak = np.abs(tau).max(axis=0)
    np.testing.assert_allclose(peak[mask], 0.7 * MAX_TREMOR_TORQUE[mask], rtol=1e-12)
    assert np.all(tau[:, ~mask] == 0)
    assert tau.shape == (300, 7)


def test_same_rng_gives_the_same_tremor_on_an_axis_whatever_the_mask():
    p = _params()
    one = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(5), 250, DT, axis_mask("EFE"), p)
    two = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(5), 250, DT, axis_mask("SAA-EFE"), p)
    np.testing.assert_array_equal(one[:, 3], two[:, 3])
    other = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(6), 250, DT, axis_mask("EFE"), p)
    assert not np.array_equal(one[:, 3], other[:, 3])


def test_affected_axes_share_the_episode_frequencies():
    tau = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(2), 2000, DT, axis_mask("SFE-EFE"), _params(5.3, 11.1))
    for axis in (0, 3):
        f, p = periodogram(tau[:, axis], fs=1 / DT)
        assert f[np.argmax(p)] == pytest.approx(5.3, abs=0.05)
        second = p * (np.abs(f - 5.3) > 1.0)
        assert f[np.argmax(second)] == pytest.approx(11.1, abs=0.05)


def test_noise_is_part_of_the_signal():
    p = _params()
    quiet = TremorGenerator(shipped_config(TremorConfig, noise_std=0.0)).episode(np.random.default_rng(0), 300, DT, axis_mask("EFE"), p)
    noisy = TremorGenerator(PHYSICS.tremor).episode(np.random.default_rng(0), 300, DT, axis_mask("EFE"), p)
    residual = noisy[:, 3] / np.abs(noisy[:, 3]).max() - quiet[:, 3] / np.abs(quiet[:, 3]).max()
    assert 0.02 < residual.std() < 0.2


def test_axis_mask_parses_cases_and_rejects_unknown_axes():
    np.testing.assert_array_equal(axis_mask("SAA-EFE"), [0, 1, 0, 1, 0, 0, 0])
    np.testing.assert_array_equal(axis_mask(["WRUD"]), [0, 0, 0, 0, 0, 0, 1])
    with pytest.raises(ValueError, match="ELB"):
        axis_mask("SAA-ELB")
