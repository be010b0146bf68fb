"""Exploration noise statistics: pink spectrum slope ≈ −1, unit std, independence, schedules."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.agent.noise import GaussianNoise, LinearSchedule, PinkNoise, powerlaw_noise


def _loglog_slope(x: np.ndarray) -> float:
    T = x.shape[-1]
    psd = (np.abs(np.fft.rfft(x, axis=-1)) ** 2).reshape(-1, T // 2 + 1).mean(0)
    f = np.fft.rfftfreq(T)
    keep = (f > 4.0 / T) & (f < 0.45)
    return float(np.polyfit(np.log(f[keep]), np.log(psd[keep]), 1)[0])


@pytest.mark.parametrize("beta", [0.0, 1.0, 2.0])
def test_powerlaw_noise_has_the_requested_spectral_slope_and_unit_std(beta):
    x = powerlaw_noise(beta, (64, 2048), np.random.default_rng(0))
    assert _loglog_slope(x) == pytest.approx(-beta, abs=0.1)
    assert x.std() == pytest.approx(1.0, rel=0.1 if beta < 2 else 0.25)
    assert abs(x.mean()) < 0.1


def test_pink_noise_sequences_are_pink_per_env_and_independent_across_envs():
    noise = PinkNoise(n_envs=4, action_dim=3, rng=np.random.default_rng(1), horizon=1024)
    x = np.stack([noise.sample() for _ in range(1024)], axis=-1)  # [env, action, t]
    assert _loglog_slope(x) == pytest.approx(-1.0, abs=0.15)
    corr = np.corrcoef(x.reshape(12, -1))
    off = corr[~np.eye(12, dtype=bool)]
    assert np.abs(off).max() < 0.5 and np.abs(off).mean() < 0.15
    assert x.std() == pytest.approx(1.0, rel=0.2)


def test_pink_noise_reset_regenerates_only_the_given_envs():
    noise = PinkNoise(n_envs=3, action_dim=2, rng=np.random.default_rng(2), horizon=50)
    first = [noise.sample() for _ in range(5)]
    seq_before = noise.seq.copy()
    noise.reset(np.array([1]))
    assert np.array_equal(noise.seq[[0, 2]], seq_before[[0, 2]])
    assert not np.allclose(noise.seq[1], seq_before[1])
    assert noise.t.tolist() == [5, 0, 5]
    assert np.array_equal(noise.sample()[0], seq_before[0, :, 5])
    assert len(first) == 5


def test_pink_noise_past_its_horizon_continues_with_a_new_sequence():
    noise = PinkNoise(n_envs=1, action_dim=1, rng=np.random.default_rng(3), horizon=8)
    xs = np.array([noise.sample()[0, 0] for _ in range(20)])
    assert np.isfinite(xs).all() and noise.t[0] == 4


def test_gaussian_noise_is_standard_normal_and_reproducible():
    a = GaussianNoise(8, 7, np.random.default_rng(4))
    x = np.stack([a.sample() for _ in range(2000)])
    assert x.std() == pytest.approx(1.0, rel=0.02) and abs(x.mean()) < 0.02
    b = GaussianNoise(8, 7, np.random.default_rng(5))
    b.load_state_dict(GaussianNoise(8, 7, np.random.default_rng(4)).state_dict())
    assert np.array_equal(b.sample(), GaussianNoise(8, 7, np.random.default_rng(4)).sample())


def test_linear_schedule_decays_to_zero_and_stays():
    s = LinearSchedule(1.0, 0.0, 100)
    assert [s(0), s(25), s(100), s(1000)] == [1.0, 0.75, 0.0, 0.0]
    assert LinearSchedule(1.0, 1.0, 0)(50) == 1.0
