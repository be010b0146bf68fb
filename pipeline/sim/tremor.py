"""Parkinsonian tremor torque: two harmonics plus Gaussian noise (model-facts §4).

Per affected axis i (joint order ``pipeline.arm.JOINTS``), sampled at t_k = k·dt (s), k = 0…T−1::

    s_i(t) = A1_i·sin(2π f1 t + φ1_i) + A2_i·sin(2π f2 t + φ2_i) + σ·rms_i·n_i(t),   n ~ N(0, 1)
    τ_i(t) = amplitude · max_torque_i · s_i(t) / max_k |s_i(t_k)|                     (N·m)

A1, A2 are linear gains from the harmonic levels in dB (A = 10^(dB/20), A1 ∈ [−5, 0] dB,
A2 ∈ [−20, −10] dB), ``rms_i`` the RMS of the two harmonics and σ = ``TremorConfig.noise_std``.
Normalisation is to unit peak over the episode, so the largest tremor torque on an axis is exactly
``amplitude × max_torque`` (N·m). One (f1, f2) and amplitude per episode, shared by the axes; levels
and phases are per axis. Axes outside ``mask`` are zero. The noise is drawn for all 7 axes whatever
the mask, so the same rng gives the same tremor on an axis in every case and for every controller
(paired evaluation). There is no random sign per sample (model-facts §8.2): the signal is periodic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from pipeline.arm import JOINTS, N_JOINTS

#: Maximum tremor torque per axis, N·m (model-facts §4).
MAX_TREMOR_TORQUE = np.array([10.0, 5.0, 2.5, 5.0, 5.0, 0.5, 0.5])


@dataclass
class TremorConfig:
    max_torque: list[float] = field(default_factory=lambda: MAX_TREMOR_TORQUE.tolist())  # N·m per axis
    noise_std: float = 0.1  # std of the white noise relative to the RMS of the two harmonics


@dataclass
class TremorParams:
    """One episode's tremor: frequencies Hz, amplitude factor (× max torque), per-axis dB levels, phases rad."""

    f1: float
    f2: float
    amplitude: float
    a1_db: np.ndarray  # [7]
    a2_db: np.ndarray  # [7]
    phase1: np.ndarray  # [7] rad
    phase2: np.ndarray  # [7] rad


def axis_mask(axes: str | Sequence[str]) -> np.ndarray:
    """Bool [7] tremor-axis mask from a case name ('SAA-EFE') or a list of joint names."""
    names = axes.split("-") if isinstance(axes, str) else list(axes)
    unknown = [a for a in names if a not in JOINTS]
    if unknown or not names:
        raise ValueError(f"unknown tremor axes {unknown or names!r}; expected names from {JOINTS}")
    return np.isin(np.array(JOINTS), names)


class TremorGenerator:
    """Generates whole-episode tremor torque sequences [T, 7] in N·m (see module docstring)."""

    def __init__(self, config: TremorConfig | None = None):
        self.config = config or TremorConfig()
        self.max_torque = np.asarray(self.config.max_torque, dtype=float)
        if self.max_torque.shape != (N_JOINTS,):
            raise ValueError(f"tremor.max_torque needs {N_JOINTS} values, got {self.max_torque.shape}")

    def episode(
        self, rng: np.random.Generator, n_steps: int, dt: float, mask: np.ndarray, params: TremorParams
    ) -> np.ndarray:
        """Tremor torque [n_steps, 7] N·m applied over steps k = 0…n_steps−1 (held for dt s each)."""
        t = np.arange(n_steps)[:, None] * dt
        a1 = 10.0 ** (np.asarray(params.a1_db) / 20.0)
        a2 = 10.0 ** (np.asarray(params.a2_db) / 20.0)
        harmonics = a1 * np.sin(2 * np.pi * params.f1 * t + params.phase1) + a2 * np.sin(
            2 * np.pi * params.f2 * t + params.phase2
        )
        rms = np.sqrt((a1**2 + a2**2) / 2.0)
        noise = rng.standard_normal((n_steps, N_JOINTS)) * (self.config.noise_std * rms)
        s = harmonics + noise
        s /= np.maximum(np.abs(s).max(axis=0), 1e-12)
        return s * (params.amplitude * self.max_torque * np.asarray(mask, dtype=float))
