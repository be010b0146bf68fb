"""Exploration noise, independent per environment, and linear decay schedules.

``GaussianNoise`` and ``PinkNoise`` return unit-variance samples ``[n_envs, action_dim]``; the
caller scales them by the exploration std (actions in [-1, 1]). Pink noise (Eberhard et al. 2023)
draws, for every environment, one coloured sequence per episode (``reset(env_ids)`` at an
episode start), power spectral density ∝ 1/f^β (β = 1: pink), made by shaping white Gaussian
noise in the frequency domain. All randomness comes from the ``np.random.Generator`` passed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


def powerlaw_noise(beta: float, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise with PSD ∝ 1/f^β along the last axis of ``shape``, unit variance per sequence.

    The lowest frequency kept is 1/T (T = shape[-1]); the DC bin is zero, the rest are
    ``f^(−β/2)``-scaled complex Gaussians (real at the Nyquist bin of an even T).
    """
    T = shape[-1]
    f = np.fft.rfftfreq(T)
    scale = np.zeros_like(f)
    scale[1:] = f[1:] ** (-beta / 2.0)
    re = rng.standard_normal((*shape[:-1], f.size)) * scale
    im = rng.standard_normal((*shape[:-1], f.size)) * scale
    if T % 2 == 0:
        im[..., -1] = 0.0
    x = np.fft.irfft(re + 1j * im, n=T, axis=-1)
    # theoretical std of x[t]: Var = (4 Σ_k s_k² + s_Nyquist²) / T²
    w = scale.copy()
    if T % 2 == 0:
        w[-1] /= 2.0
    sigma = 2.0 * np.sqrt(np.sum(w**2)) / T
    return x / sigma


class GaussianNoise:
    """White N(0, 1) noise ``[n_envs, action_dim]`` per step."""

    def __init__(self, n_envs: int, action_dim: int, rng: np.random.Generator):
        self.n_envs, self.action_dim, self.rng = n_envs, action_dim, rng

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        pass

    def sample(self) -> np.ndarray:
        return self.rng.standard_normal((self.n_envs, self.action_dim))

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]


class PinkNoise:
    """Per-env 1/f^β sequences of ``horizon`` steps, regenerated at each episode start.

    An episode longer than ``horizon`` continues with a fresh sequence (set ``horizon`` to the
    longest episode so that one sequence covers one episode).
    """

    def __init__(self, n_envs: int, action_dim: int, rng: np.random.Generator, horizon: int = 1024, beta: float = 1.0):
        self.n_envs, self.action_dim, self.rng = n_envs, action_dim, rng
        self.horizon, self.beta = horizon, beta
        self.seq = np.zeros((n_envs, action_dim, horizon))
        self.t = np.zeros(n_envs, dtype=np.int64)
        self.reset()

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """New sequences for ``env_ids`` (all when None): call when their episodes start."""
        ids = np.arange(self.n_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64).reshape(-1)
        if ids.size:
            self.seq[ids] = powerlaw_noise(self.beta, (ids.size, self.action_dim, self.horizon), self.rng)
            self.t[ids] = 0

    def sample(self) -> np.ndarray:
        exhausted = np.flatnonzero(self.t >= self.horizon)
        if exhausted.size:
            self.reset(exhausted)
        out = self.seq[np.arange(self.n_envs), :, self.t]
        self.t += 1
        return out

    def state_dict(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "seq": self.seq.copy(), "t": self.t.copy()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.seq = state["seq"].copy()
        self.t = state["t"].copy()


@dataclass(frozen=True)
class LinearSchedule:
    """``start`` at step 0, linearly to ``end`` at step ``duration``, constant after."""

    start: float
    end: float
    duration: int

    def __call__(self, step: int) -> float:
        if self.duration <= 0:
            return self.end
        frac = min(max(step / self.duration, 0.0), 1.0)
        return self.start + (self.end - self.start) * frac
