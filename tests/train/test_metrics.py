"""The training curves' per-episode figures (``EpisodeStats``) on deviations with known answers."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import VectorEnv

from pipeline.signal import voluntary_deviation_deg
from pipeline.train.episodes import EpisodeStats

RATE = 40.0
T = np.arange(300) / RATE


class _Replay(VectorEnv):
    """One copy that plays the given deviation and its free twin (rad, [T, 7]) as one episode."""

    def __init__(self, dev: np.ndarray, dev_free: np.ndarray):
        self.num_envs = 1
        self.single_observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1, 1))
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1, 1))
        self.dev, self.dev_free, self.t = dev, dev_free, 0

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros((1, 1)), {}

    def step(self, actions):
        info = {"deviation": self.dev[self.t][None], "deviation_free": self.dev_free[self.t][None],
                "forces": np.full((1, 7), 2.0)}
        self.t += 1
        done = np.array([self.t == len(self.dev)])
        return np.zeros((1, 1)), np.ones(1), np.zeros(1, bool), done, info


def _episode(dev: np.ndarray, dev_free: np.ndarray, axes: list[int]):
    stats = EpisodeStats(_Replay(dev, dev_free), np.array(axes), RATE)
    stats.reset(seed=0)
    for _ in range(len(dev)):
        stats.step(np.zeros((1, 1)))
    (summary,) = stats.drain()
    return summary


def _on(axis: int, signal: np.ndarray) -> np.ndarray:
    out = np.zeros((len(T), 7))
    out[:, axis] = signal
    return out


def test_scaled_tremor_gives_the_power_ratio_as_a_fraction():
    free = _on(3, 0.02 * np.sin(2 * np.pi * 5 * T)) + _on(1, 0.01 * np.sin(2 * np.pi * 9 * T))
    ep = _episode(0.3 * free, free, [1, 3])
    assert ep.suppression == pytest.approx({"SAA": 1 - 0.09, "EFE": 1 - 0.09}, abs=1e-9)
    assert ep.length == len(T) and ep.episode_return == len(T) and ep.mean_force_n == pytest.approx(14.0)


def test_slow_motion_does_not_count_as_tremor_and_amplified_tremor_is_negative():
    free = _on(3, 0.02 * np.sin(2 * np.pi * 5 * T))
    drift = _on(3, 0.2 * np.sin(2 * np.pi * 0.3 * T))
    assert _episode(drift + 0.1 * free, free, [3]).suppression["EFE"] > 0.95
    assert _episode(2 * free, free, [3]).suppression["EFE"] == pytest.approx(-3.0)
    assert np.isnan(_episode(free, np.zeros_like(free), [3]).suppression["EFE"])


def test_voluntary_rms_is_the_evaluations_voluntary_deviation():
    dev = _on(3, np.deg2rad(2.0) + 0.02 * np.sin(2 * np.pi * 6 * T))
    ep = _episode(dev, dev, [3])
    assert ep.voluntary_rms_deg["EFE"] == pytest.approx(2.0, abs=0.1)
    assert ep.voluntary_rms_deg["EFE"] == voluntary_deviation_deg(dev, RATE)[3]
