"""Training-time measures of one episode: tremor suppression and voluntary-motion interference.

These are the training curves' figures (the evaluation stage has the reference implementation of
the reported metrics). Inputs are per-step joint deviations from the reference, rad, shape
``[T, n_axes]``, sampled at ``rate_hz``:

- tremor suppression = 1 - P_band(dev) / P_band(dev_free), with P_band the power of the deviation
  in the tremor band (default 3-13 Hz, Hann-windowed periodogram) with the exoskeleton (``dev``)
  and for the same tremor without it (``dev_free``); 1 = all tremor removed, < 0 = amplified.
- voluntary-motion difference = RMS, deg, of the low-pass (< 2 Hz) part of ``dev``: how far the
  slow, intended motion is off the reference (the tremor band lies above 3 Hz).
"""

from __future__ import annotations

import numpy as np
from scipy import signal


def band_power(x: np.ndarray, rate_hz: float, band: tuple[float, float]) -> np.ndarray:
    """Power of ``x`` [T, ...] (mean removed, Hann window) in ``band`` Hz, per trailing column."""
    x = np.asarray(x, dtype=np.float64)
    x = x - x.mean(axis=0, keepdims=True)
    window = np.hanning(len(x)).reshape(-1, *([1] * (x.ndim - 1)))
    spectrum = np.abs(np.fft.rfft(x * window, axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(x), 1.0 / rate_hz)
    in_band = (freqs >= band[0]) & (freqs <= band[1])
    return spectrum[in_band].sum(axis=0)


def tremor_suppression(dev: np.ndarray, dev_free: np.ndarray, rate_hz: float,
                       band: tuple[float, float] = (3.0, 13.0)) -> np.ndarray:
    """Fraction of tremor-band power removed per axis (see module doc); NaN where there is no tremor."""
    p_free = band_power(dev_free, rate_hz, band)
    p = band_power(dev, rate_hz, band)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p_free > 0, 1.0 - p / p_free, np.nan)


def voluntary_rms_deg(dev: np.ndarray, rate_hz: float, cutoff_hz: float = 2.0) -> np.ndarray:
    """RMS, deg, of the < ``cutoff_hz`` part (zero-phase Butterworth) of a deviation [T, ...] in rad."""
    dev = np.asarray(dev, dtype=np.float64)
    sos = signal.butter(2, cutoff_hz, fs=rate_hz, output="sos")
    slow = signal.sosfiltfilt(sos, dev, axis=0, padlen=min(len(dev) - 1, 12))
    return np.degrees(np.sqrt(np.mean(slow**2, axis=0)))
