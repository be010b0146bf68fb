"""Estimators on sampled time series shared by training and evaluation: tremor-band power, its
reduction, zero-phase low- and band-pass filters, RMS and the voluntary (slow) deviation.

Arrays have time along axis 0, sampled at ``fs`` Hz (40 Hz in the simulator); angles in rad in,
degrees out where stated. Definitions: docs/metrics.md. The training curves
(``pipeline.train.episodes``) and the evaluation (``pipeline.evaluate``) both measure with these,
so the suppression logged while training is the one the evaluation reports.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import signal

TREMOR_BAND_HZ = (3.0, 13.0)
VOLUNTARY_CUTOFF_HZ = 2.0
WELCH_SEGMENT = 128  # samples per Welch segment (3.2 s at 40 Hz); ``evaluate.welch_segment``
_TINY = 1e-20


def band_power(x: np.ndarray, fs: float, band: Sequence[float] = TREMOR_BAND_HZ, nperseg: int = WELCH_SEGMENT) -> np.ndarray:
    """Power of ``x`` inside ``band`` (Hz), per column: ∫ PSD df over band, units of x².

    Welch's method (Hann window, 50 % overlap, mean removed) with segments of ``nperseg`` samples,
    shortened to the episode length if it is shorter. x: [T] or [T, C]; returns a scalar or [C].
    """
    x = np.asarray(x, dtype=float)
    if x.shape[0] < 8:
        raise ValueError(f"band_power needs at least 8 samples, got {x.shape[0]}")
    f, psd = signal.welch(x, fs=fs, nperseg=min(nperseg, x.shape[0]), axis=0, detrend="constant")
    lo, hi = band
    sel = (f >= lo) & (f <= hi)
    df = f[1] - f[0]
    return psd[sel].sum(axis=0) * df


def power_reduction(p_ctrl: np.ndarray, p_free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(reduction %, change dB) of power ``p_ctrl`` against ``p_free``.

    reduction % = 100·(1 − P_ctrl/P_free)  (100 = all removed, negative = amplified);
    change dB   = 10·log10(P_ctrl/P_free)   (negative = suppressed). NaN where P_free is 0.
    """
    p_ctrl = np.asarray(p_ctrl, dtype=float)
    p_free = np.asarray(p_free, dtype=float)
    ok = p_free > _TINY
    ratio = np.where(ok, p_ctrl / np.where(ok, p_free, 1.0), np.nan)
    with np.errstate(divide="ignore"):
        db = np.where(ok, 10.0 * np.log10(np.maximum(ratio, _TINY)), np.nan)
    return 100.0 * (1.0 - ratio), db


def lowpass(x: np.ndarray, fs: float, cutoff_hz: float = VOLUNTARY_CUTOFF_HZ, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``x`` along time (axis 0).

    Gustafsson's initial conditions keep the episode's ends free of the padding transients that
    would otherwise read as spurious slow deviation.
    """
    b, a = signal.butter(order, cutoff_hz, btype="lowpass", fs=fs)
    return signal.filtfilt(b, a, np.asarray(x, dtype=float), axis=0, method="gust")


def bandpass(x: np.ndarray, fs: float, band: Sequence[float] = TREMOR_BAND_HZ, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass of ``x`` along time (axis 0); the upper edge is kept below Nyquist."""
    hi = min(band[1], 0.95 * fs / 2.0)
    sos = signal.butter(order, (band[0], hi), btype="bandpass", fs=fs, output="sos")
    x = np.asarray(x, dtype=float)  # scipy's default pad length, shortened for a short (diverged) episode
    padlen = min(3 * (2 * len(sos) + 1 - min((sos[:, 2] == 0).sum(), (sos[:, 5] == 0).sum())), x.shape[0] - 1)
    return signal.sosfiltfilt(sos, x, axis=0, padlen=padlen)


def rms(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Root mean square along ``axis``."""
    return np.sqrt(np.mean(np.square(np.asarray(x, dtype=float)), axis=axis))


def tremor_power_reduction(
    deviation: np.ndarray, deviation_free: np.ndarray, fs: float, band: Sequence[float] = TREMOR_BAND_HZ
) -> tuple[np.ndarray, np.ndarray]:
    """Tremor suppression per joint: tremor-band power of the joint deviation, controlled vs free.

    deviation, deviation_free: [T, J] joint angle minus reference (rad), with and without the
    exoskeleton, same episode. Returns (reduction %, change dB), each [J]; see ``power_reduction``.
    """
    return power_reduction(band_power(deviation, fs, band), band_power(deviation_free, fs, band))


def voluntary_deviation_deg(deviation: np.ndarray, fs: float, cutoff_hz: float = VOLUNTARY_CUTOFF_HZ) -> np.ndarray:
    """Interference with voluntary motion per joint, deg: RMS over the episode of the low-passed
    (< ``cutoff_hz``) difference between the trajectory and the reference.

    deviation: [T, J] trajectory minus reference, rad. Returns [J] in degrees. With no exoskeleton
    this is what the tremor's own slow components leave (the ``none`` baseline shows it).
    """
    return np.degrees(rms(lowpass(deviation, fs, cutoff_hz)))
