"""Spectral pieces that the joint-angle (identify.py) and the wrist (wrist.py) tremor identification share.

* ``bandpass_sos``: 4th-order Butterworth band-pass, the high edge kept below 0.45 × the rate.
* ``spectral_peak``: the largest PSD value in a band, its frequency refined by a parabola through
  the log-PSD.
* ``fundamental`` / ``fundamental_envelope``: a signal band-passed (zero phase) to the
  fundamental ± a half-width and its Hilbert envelope, divided by the filter's gain at the
  fundamental, so that a sine of amplitude a has envelope a at any frequency (no band edge
  attenuates it).
* ``active_mask``: where the tremor is on: the envelope above a small fraction of its 95th
  percentile, eroded by a margin at every edge (the on/off ramps and the filter's settling are
  not the tremor's amplitude). The fraction is low enough that the troughs of a modulation up to
  depth 0.6 stay in (trough/peak = (1 − d)/(1 + d) = 0.25 > 0.2): the mean envelope over the mask
  is then the mean amplitude, unbiased at any depth (docs/tremor.md).
* ``modulation_depth``: the depth of a sinusoidal modulation with the envelope's relative spread,
  √2 · std / mean.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, signal


class TooShort(ValueError):
    """A recording too short (or too slowly sampled) for the tremor band."""


def bandpass_sos(lo: float, hi: float, fs: float) -> np.ndarray:
    """Second-order sections of a 4th-order Butterworth band-pass [lo, hi] Hz (hi capped at 0.45 fs)."""
    return signal.butter(4, [lo, min(hi, 0.45 * fs)], btype="bandpass", fs=fs, output="sos")


def spectral_peak(f: np.ndarray, p: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """(frequency, PSD) of the largest value of ``p`` in [lo, hi], interpolated on the dB scale."""
    idx = np.flatnonzero((f >= lo) & (f <= hi))
    if idx.size == 0:
        return float("nan"), 0.0
    i = idx[np.argmax(p[idx])]
    if 0 < i < len(f) - 1 and min(p[i - 1], p[i], p[i + 1]) > 0:
        a, b, c = np.log(p[i - 1 : i + 2])
        denom = a - 2 * b + c
        shift = float(np.clip(0.5 * (a - c) / denom, -0.5, 0.5)) if b >= max(a, c) and denom < 0 else 0.0
        return float(f[i] + shift * (f[1] - f[0])), float(p[i])
    return float(f[i]), float(p[i])


def fundamental(x: np.ndarray, centre: float, halfwidth: float, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(``x`` band-passed along axis 0 to ``centre`` ± ``halfwidth`` Hz, zero phase; its Hilbert
    envelope), both in the units of ``x`` and divided by the filter's gain at ``centre``."""
    sos = bandpass_sos(max(0.5, centre - halfwidth), centre + halfwidth, fs)
    _, h = signal.sosfreqz(sos, worN=[centre], fs=fs)
    narrow = signal.sosfiltfilt(sos, x, axis=0, padtype="even") / float(np.abs(h[0]) ** 2)
    return narrow, np.abs(signal.hilbert(narrow, axis=0))


def fundamental_envelope(x: np.ndarray, centre: float, halfwidth: float, fs: float) -> np.ndarray:
    """The envelope of ``fundamental``."""
    return fundamental(x, centre, halfwidth, fs)[1]


def active_mask(env: np.ndarray, fs: float, fraction: float, erode_s: float) -> np.ndarray:
    """[N] bool: ``env`` at least ``fraction`` × its 95th percentile, less ``erode_s`` seconds at
    every edge of each active stretch (the recording's ends count as edges). Where the erosion
    would leave nothing, the stretches as thresholded."""
    above = env >= fraction * np.percentile(env, 95)
    k = int(round(erode_s * fs))
    if k == 0:
        return above
    eroded = ndimage.binary_erosion(above, structure=np.ones(2 * k + 1, bool), border_value=0)
    return eroded if eroded.any() else above


def modulation_depth(env: np.ndarray) -> float:
    """√2 · std / mean of an amplitude envelope: d for an envelope a·(1 + d·sin(2π f_m t))."""
    mean = float(np.mean(env))
    return float(np.sqrt(2.0) * np.std(env) / mean) if mean > 0 else 0.0
