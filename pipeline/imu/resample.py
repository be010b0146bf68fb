"""Anti-aliased resampling of joint-angle trajectories onto the simulation's step times."""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, sosfiltfilt


def lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0; unchanged where cutoff_hz <= 0 or too short."""
    if cutoff_hz <= 0 or cutoff_hz >= 0.5 * rate_hz:
        return x
    sos = butter(order, cutoff_hz, fs=rate_hz, output="sos")
    padlen = 3 * (2 * len(sos) + 1)
    if len(x) <= padlen:
        return x
    return sosfiltfilt(sos, x, axis=0)


def step_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """t_k = k / rate_hz for every step k with t_k <= duration_s (s)."""
    n = int(np.floor(duration_s * rate_hz + 1e-9)) + 1
    return np.arange(n) / rate_hz


def resample(t: np.ndarray, x: np.ndarray, rate_hz: float, cutoff_hz: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(t_new, x_new): x [N, k] sampled at times t (s, from 0) onto step_times at rate_hz.

    A low-pass at cutoff_hz (input rate taken from t) precedes linear interpolation; choose it at or
    below half the output rate to avoid aliasing.
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float).reshape(len(t), -1)
    if len(t) > 1:
        x = lowpass(x, 1.0 / np.median(np.diff(t)), cutoff_hz)
    t_new = step_times(t[-1] - t[0], rate_hz) + t[0]
    x_new = np.stack([np.interp(t_new, t, col) for col in x.T], axis=1)
    return t_new - t[0], x_new
