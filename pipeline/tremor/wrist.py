"""Tremor from one wrist-worn sensor (gyroscope, accelerometer optional), in the sensor's frame.

Input: a plain time series per recording (``WristRecording``: t s, gyro [N, 3] rad/s, acc [N, 3]
m/s² or None, the rate in Hz). Per ``wrist.window_s`` window (4 s, from the first sample, full
windows only), on the gyro in deg/s:

* spectrum: the Hann periodogram of each axis (linearly detrended, zero-padded to
  ``frequency_step_hz``), summed over the three axes. The sum of the per-axis spectra does not
  depend on the sensor's orientation and, unlike the spectrum of the gyro's magnitude, does not
  double the frequency of a rotation that swings about zero;
* dominant frequency: its peak in ``band_hz`` (3–13 Hz), refined on the log scale; ``peak_ratio``:
  that peak over the band's median;
* amplitude: the Hilbert envelope of the fundamental (each axis band-passed to the window's
  frequency ± ``fundamental_halfwidth_hz``, the three envelopes' root sum of squares: the
  magnitude of the angular-rate vector's oscillation, the peak rate of a tremor about one axis),
  its mean over the window in deg/s, and the angle amplitude it implies at that frequency,
  ``amplitude_deg = amplitude_deg_s / (2π f)``; the principal axis (largest eigenvector of the
  fundamental's 3 × 3 covariance) and its share of the fundamental's variance;
* at rest (no voluntary movement: rest or a held posture): the gyro's power in
  ``wrist.rest_band_hz`` (0.5–3 Hz) at most ``wrist.rest_max_power_deg2_s2``; with the
  accelerometer, also the gravity cue: the direction of the low-passed acceleration
  (``wrist.gravity_lowpass_hz``) strays at most ``wrist.rest_max_tilt_deg`` from its mean over
  the window (slow movements that the gyro's band misses);
* tremor: the peak's angle amplitude at least ``min_amplitude_deg``, the peak at least
  ``min_peak_ratio`` × the band's median, and above every value of the spectrum in the
  ``wrist.edge_guard_hz`` below the band (a voluntary movement's spectrum, falling from below the
  band, is not a tremor peak).

Per recording and per subject (``wrist_document``): frequency and harmonic of the mean spectrum
of the tremor windows, the envelope's distribution over them (deg/s and deg), its modulation
depth and frequency, the share of the at-rest windows with tremor, and (per subject) the mean
summed spectrum of those windows and of all windows. Without a tremor window
the same figures describe the largest 3–13 Hz component of the at-rest windows (all windows where
none is at rest), and ``status`` says why it is not tremor. Schema: docs/tremor.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from pipeline.errors import DataError
from pipeline.tremor.spectral import fundamental, modulation_depth, spectral_peak

SCHEMA = "tremor-wrist/1"


@dataclass
class WristTremorConfig:
    """``tremor.wrist`` in params.yaml: what only the wrist path uses (the band, the envelope's
    half-width, the harmonic search and the tremor criterion are ``tremor``'s own)."""

    window_s: float  # analysis window, s
    rest_band_hz: list[float]  # voluntary movement's band of the gyro, Hz
    rest_max_power_deg2_s2: float  # at rest: the gyro's power in rest_band_hz at most this, (deg/s)²
    gravity_lowpass_hz: float  # the gravity cue: acceleration low-passed at this, Hz
    rest_max_tilt_deg: float  # at rest: gravity's direction within this of its window mean, deg
    edge_guard_hz: float  # a tremor peak stands above the spectrum this far below the band, Hz
    envelope_pad_s: float  # each window's envelope is filtered with this much of its neighbours, s
    modulation_min_s: float  # the modulation frequency is measured on tremor stretches this long, s
    modulation_band_hz: list[float]  # ... as the envelope's spectral peak in this band, Hz

    def problems(self) -> list[str]:
        out = [f"wrist.{k} must be > 0, got {getattr(self, k)}" for k in
               "window_s rest_max_power_deg2_s2 gravity_lowpass_hz rest_max_tilt_deg modulation_min_s".split()
               if not getattr(self, k) > 0]  # fmt: skip
        for k in ("rest_band_hz", "modulation_band_hz"):
            lo, hi = getattr(self, k)
            if not 0 < lo < hi:
                out.append(f"wrist.{k} must be [low, high] with 0 < low < high, got {getattr(self, k)}")
        out += [f"wrist.{k} must be >= 0, got {getattr(self, k)}" for k in ("edge_guard_hz", "envelope_pad_s") if getattr(self, k) < 0]
        return out


@dataclass
class WristRecording:
    """One wrist recording: times ``t`` [N] s, gyro [N, 3] rad/s and acc [N, 3] m/s² (None: no
    accelerometer) in the sensor's frame, sampled uniformly at ``rate_hz``; ``source`` is the file
    it came from (named in errors)."""

    name: str
    t: np.ndarray
    gyr_rad_s: np.ndarray
    acc_m_s2: np.ndarray | None
    rate_hz: float
    task: str = ""
    take: int | None = None
    source: str | Path | None = None


@dataclass
class WristWindow:
    """What one window says (deg/s, deg, Hz; the sensor's frame)."""

    start_s: float
    at_rest: bool
    tremor: bool
    dominant_hz: float
    peak_ratio: float
    amplitude_deg_s: float  # mean envelope of the fundamental's angular-rate vector
    amplitude_deg: float  # the angle amplitude that implies at dominant_hz
    tremor_power_deg2_s2: float  # summed-axis power within dominant_hz ± fundamental_halfwidth_hz
    band_power_deg2_s2: float  # ... in band_hz
    rest_power_deg2_s2: float  # ... in wrist.rest_band_hz
    tilt_deg: float | None  # gravity's largest deviation from its window mean (None: no accelerometer)
    axis: list[float]  # principal axis of the fundamental, sensor frame (unit vector)
    axis_share: float  # its share of the fundamental's variance
    status: str  # "tremor", or why not


def check_wrist_recording(rec: WristRecording, band_hz: list[float], min_duration_s: float, window_s: float) -> None:
    """DataError naming ``rec.source`` where the recording is malformed, too short for one window
    (or ``min_duration_s``) or sampled too slowly for the band (below 2.2 × its high edge)."""
    where = rec.source or rec.name
    gyr = np.asarray(rec.gyr_rad_s)
    n = len(gyr)
    if gyr.ndim != 2 or gyr.shape[1] != 3:
        raise DataError(where, f"gyro must be [N, 3], got shape {gyr.shape}")
    if rec.acc_m_s2 is not None and np.shape(rec.acc_m_s2) != gyr.shape:
        raise DataError(where, f"acc shape {np.shape(rec.acc_m_s2)} differs from the gyro's {gyr.shape}")
    if len(rec.t) != n:
        raise DataError(where, f"{len(rec.t)} times for {n} samples")
    for label, x in (("time", rec.t), ("gyro", gyr), ("acc", rec.acc_m_s2)):
        bad = None if x is None else np.flatnonzero((~np.isfinite(np.asarray(x, float))).reshape(n, -1).any(axis=1))
        if bad is not None and bad.size:
            raise DataError(where, f"{label} is NaN or infinite at sample {int(bad[0])}")
    if n > 1 and not np.all(np.diff(rec.t) > 0):
        raise DataError(where, f"time is not increasing (sample {int(np.flatnonzero(np.diff(rec.t) <= 0)[0]) + 1})")
    if not rec.rate_hz >= 2.2 * band_hz[1]:
        raise DataError(where, f"sample rate {rec.rate_hz:g} Hz is too low for the tremor band {band_hz} Hz (at least {2.2 * band_hz[1]:g} Hz)")
    need = max(min_duration_s, window_s)
    if n / rec.rate_hz < need:
        raise DataError(where, f"{n / rec.rate_hz:.2f} s long, the wrist tremor identification needs at least {need:g} s")


def window_starts(n: int, fs: float, window_s: float) -> np.ndarray:
    """First sample of each full window of ``window_s`` s in ``n`` samples."""
    w = int(round(window_s * fs))
    return np.arange(0, n - w + 1, w)


def window_spectra(gyr_deg_s: np.ndarray, starts: np.ndarray, w: int, fs: float, step_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [F] Hz, PSD [W, F, 3] (deg/s)²/Hz): each window's Hann periodogram per axis."""
    nfft = max(w, int(2 ** np.ceil(np.log2(fs / step_hz))))
    segs = np.stack([gyr_deg_s[s : s + w] for s in starts])  # [W, w, 3]
    f, p = signal.periodogram(segs, fs=fs, window="hann", nfft=nfft, detrend="linear", axis=1)
    return f, p


def _band(f: np.ndarray, p: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Power in [lo, hi) of PSDs p [..., F] on grid f."""
    m = (f >= lo) & (f < hi)
    return p[..., m].sum(axis=-1) * (f[1] - f[0])


def gravity_tilt(acc: np.ndarray, starts: np.ndarray, w: int, fs: float, lowpass_hz: float) -> np.ndarray:
    """[W] deg: the largest angle between the low-passed acceleration's direction and its mean over
    each window."""
    sos = signal.butter(2, min(lowpass_hz, 0.45 * fs), btype="lowpass", fs=fs, output="sos")
    g = signal.sosfiltfilt(sos, acc, axis=0, padtype="even")
    g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-9)
    out = []
    for s in starts:
        seg = g[s : s + w]
        mean = seg.mean(axis=0)
        mean /= max(np.linalg.norm(mean), 1e-9)
        out.append(float(np.degrees(np.arccos(np.clip(seg @ mean, -1.0, 1.0))).max()))
    return np.array(out)


def _window_fundamental(gyr_deg_s: np.ndarray, s: int, w: int, fs: float, centre: float, halfwidth: float,
                        pad: int) -> tuple[np.ndarray, np.ndarray]:
    """(envelope [w] deg/s, fundamental [w, 3] deg/s) of the window at sample ``s``: the three axes
    band-passed to ``centre`` ± ``halfwidth`` with ``pad`` samples of context either side; the
    envelope is the root sum of squares of the axes' envelopes (the analytic vector's magnitude)."""
    a, b = max(0, s - pad), min(len(gyr_deg_s), s + w + pad)
    x = gyr_deg_s[a:b] - gyr_deg_s[a:b].mean(axis=0)
    narrow, env = fundamental(x, centre, halfwidth, fs)
    keep = slice(s - a, s - a + w)
    return np.sqrt((env[keep] ** 2).sum(axis=1)), narrow[keep]


def _principal_axis(x: np.ndarray) -> tuple[list[float], float]:
    """(unit vector, share of the variance) of the largest eigenvector of ``x`` [n, 3]'s covariance;
    sign: its largest component positive."""
    vals, vecs = np.linalg.eigh(x.T @ x)
    v = vecs[:, -1] * np.sign(vecs[np.argmax(np.abs(vecs[:, -1])), -1])
    return [round(float(c), 4) for c in v], float(vals[-1] / max(vals.sum(), 1e-30))


@dataclass
class _Analysis:
    """A recording's windows and what its summary needs: the summed PSD per window [W, F], the
    envelope samples per window [W, w] (deg/s) and the fundamentals [W, w, 3]."""

    rec: WristRecording
    windows: list[WristWindow]
    f: np.ndarray
    psd: np.ndarray
    envelope: np.ndarray
    fundamental: np.ndarray


def analyse_recording(rec: WristRecording, cfg) -> _Analysis:
    """Per-window figures of ``rec`` (module docstring); ``cfg`` a ``TremorIdentificationConfig``."""
    wc: WristTremorConfig = cfg.wrist
    check_wrist_recording(rec, cfg.band_hz, cfg.min_duration_s, wc.window_s)
    fs, lo, hi = float(rec.rate_hz), *cfg.band_hz
    gyr = np.rad2deg(np.asarray(rec.gyr_rad_s, float))
    w = int(round(wc.window_s * fs))
    starts = window_starts(len(gyr), fs, wc.window_s)
    f, p_axes = window_spectra(gyr, starts, w, fs, cfg.frequency_step_hz)
    psd = p_axes.sum(axis=2)  # [W, F]
    rest_power = _band(f, psd, *wc.rest_band_hz)
    band_power = _band(f, psd, lo, hi)
    tilt = None if rec.acc_m_s2 is None else gravity_tilt(np.asarray(rec.acc_m_s2, float), starts, w, fs, wc.gravity_lowpass_hz)
    in_band = (f >= lo) & (f <= hi)
    guard = (f >= lo - wc.edge_guard_hz) & (f < lo)
    pad = int(round(wc.envelope_pad_s * fs))
    windows, envs, funds = [], [], []
    for k, s in enumerate(starts):
        freq, peak = spectral_peak(f, psd[k], lo, hi)
        ratio = peak / max(float(np.median(psd[k, in_band])), 1e-30)
        env, fund = _window_fundamental(gyr, s, w, fs, freq, cfg.fundamental_halfwidth_hz, pad)
        amp = float(env.mean())
        amp_deg = amp / (2 * np.pi * freq)
        axis, share = _principal_axis(fund)
        still = bool(rest_power[k] <= wc.rest_max_power_deg2_s2 and (tilt is None or tilt[k] <= wc.rest_max_tilt_deg))
        reasons = []
        if amp_deg < cfg.min_amplitude_deg:
            reasons.append(f"amplitude {amp_deg:.2f} deg < {cfg.min_amplitude_deg:g} deg")
        if ratio < cfg.min_peak_ratio:
            reasons.append(f"spectral peak {ratio:.1f}x the band's median < {cfg.min_peak_ratio:g}x")
        if guard.any() and peak <= psd[k, guard].max():
            reasons.append(f"no peak: the spectrum falls into the band from below {lo:g} Hz")
        half = cfg.fundamental_halfwidth_hz
        windows.append(
            WristWindow(
                start_s=round(float(rec.t[s] - rec.t[0]), 4), at_rest=still, tremor=not reasons,
                dominant_hz=round(freq, 3), peak_ratio=round(ratio, 2),
                amplitude_deg_s=round(amp, 4), amplitude_deg=round(float(amp_deg), 5),
                tremor_power_deg2_s2=round(float(_band(f, psd[k], freq - half, freq + half)), 4),
                band_power_deg2_s2=round(float(band_power[k]), 4), rest_power_deg2_s2=round(float(rest_power[k]), 4),
                tilt_deg=None if tilt is None else round(float(tilt[k]), 3), axis=axis, axis_share=round(share, 4),
                status="tremor" if not reasons else "no tremor found: " + "; ".join(reasons),
            )  # fmt: skip
        )
        envs.append(env)
        funds.append(fund)
    return _Analysis(rec, windows, f, psd, np.array(envs), np.array(funds))


def _stretches(flags: list[bool]) -> list[tuple[int, int]]:
    """[first, last + 1) of each run of True in ``flags``."""
    out, start = [], None
    for i, v in enumerate([*flags, False]):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append((start, i))
            start = None
    return out


def _modulation_hz(analyses: list[_Analysis], cfg) -> float | None:
    """The envelope's spectral peak in ``wrist.modulation_band_hz`` over the tremor stretches of at
    least ``wrist.modulation_min_s`` (their periodograms averaged on one grid); None: no such stretch."""
    wc = cfg.wrist
    grid = np.arange(0.0, wc.modulation_band_hz[1] + 0.5, 0.01)
    acc, n = np.zeros_like(grid), 0
    for a in analyses:
        fs = a.rec.rate_hz
        for i, j in _stretches([w.tremor for w in a.windows]):
            env = a.envelope[i:j].reshape(-1)
            if len(env) / fs < wc.modulation_min_s:
                continue
            f, p = signal.periodogram(env, fs=fs, window="hann", detrend="linear", nfft=max(len(env), int(2 ** np.ceil(np.log2(fs / 0.01)))))
            acc += np.interp(grid, f, p)
            n += 1
    if n == 0:
        return None
    freq, _ = spectral_peak(grid, acc / n, *wc.modulation_band_hz)
    return round(freq, 3)


def _quantiles(x: np.ndarray) -> dict[str, float]:
    return {"mean": round(float(np.mean(x)), 4), "p10": round(float(np.percentile(x, 10)), 4),
            "p50": round(float(np.percentile(x, 50)), 4), "p90": round(float(np.percentile(x, 90)), 4)}  # fmt: skip


def summarise(analyses: list[_Analysis], cfg) -> dict:
    """Frequency, harmonic, amplitude distribution, modulation and rest-tremor share of the windows
    of ``analyses`` (one recording, or a subject's), docs/tremor.md."""
    lo, hi = cfg.band_hz
    rows = [(a, k, w) for a in analyses for k, w in enumerate(a.windows)]
    tremor = [r for r in rows if r[2].tremor]
    rest = [r for r in rows if r[2].at_rest]
    use = tremor or rest or rows
    grid = analyses[0].f
    psd = np.mean([np.interp(grid, a.f, a.psd[k]) for a, k, _ in use], axis=0)
    freq, peak = spectral_peak(grid, psd, lo, hi)
    fs_min = min(a.rec.rate_hz for a in analyses)
    h_lo, h_hi = 2 * freq - cfg.harmonic_search_hz, min(2 * freq + cfg.harmonic_search_hz, 0.45 * fs_min)
    h_freq, h_peak = spectral_peak(grid, psd, h_lo, h_hi) if h_hi > h_lo else (float("nan"), 0.0)
    h_found = bool(tremor and np.isfinite(h_freq) and h_peak > 0 and peak > 0)  # no tremor: no harmonic to speak of
    h_rate = float(np.sqrt(h_peak / peak)) if h_found else None
    env = np.concatenate([a.envelope[k] for a, k, _ in use])
    env_deg = np.concatenate([a.envelope[k] / (2 * np.pi * w.dominant_hz) for a, k, w in use])
    axis, share = _principal_axis(np.concatenate([a.fundamental[k] for a, k, _ in use]))
    n_rest_tremor = sum(1 for r in rest if r[2].tremor)
    if tremor:
        status = "tremor"
    else:
        best = max(use, key=lambda r: r[2].amplitude_deg)[2]
        status = "no tremor found: " + best.status.removeprefix("no tremor found: ") + f" (the largest window, at {best.start_s:g} s)"
    return {
        "tremor": bool(tremor),
        "status": status,
        "from_windows": "tremor" if tremor else "at_rest" if rest else "all",
        "frequency_hz": round(freq, 3),
        "harmonic_hz": round(h_freq, 3) if h_found else None,
        "harmonic_ratio_rate": round(h_rate, 4) if h_rate is not None else None,
        "harmonic_ratio_angle": round(h_rate * freq / h_freq, 4) if h_rate is not None else None,
        "amplitude_deg_s": _quantiles(env),
        "amplitude_deg": _quantiles(env_deg),
        "modulation_depth": round(modulation_depth(env), 4),
        "modulation_hz": _modulation_hz(analyses, cfg) if tremor else None,
        "principal_axis": axis,
        "principal_axis_share": round(share, 4),
        "windows_total": len(rows),
        "windows_at_rest": len(rest),
        "windows_tremor": len(tremor),
        "windows_rest_tremor": n_rest_tremor,
        "rest_tremor_share": round(n_rest_tremor / len(rest), 4) if rest else None,
    }


def subject_spectrum(analyses: list[_Analysis], cfg, described: str) -> dict:
    """The mean summed-axis gyro PSD ((deg/s)²/Hz, 0 to ``spectrum_max_hz``) of the windows the
    figures describe (``described``: tremor, at_rest or all) and of all windows."""
    grid = analyses[0].f
    keep = grid <= cfg.spectrum_max_hz
    rows = [(a, k, w) for a in analyses for k, w in enumerate(a.windows)]
    pick = {"tremor": lambda w: w.tremor, "at_rest": lambda w: w.at_rest, "all": lambda w: True}

    def mean_psd(windows) -> list[float]:
        psd = np.mean([np.interp(grid, a.f, a.psd[k]) for a, k, _ in windows], axis=0)
        return [float(f"{v:.4g}") for v in psd[keep]]

    return {"frequency_hz": [round(float(v), 4) for v in grid[keep]],
            "psd_deg2_s2_per_hz": {described: mean_psd([r for r in rows if pick[described](r[2])]),
                                   **({} if described == "all" else {"all": mean_psd(rows)})}}  # fmt: skip


def wrist_document(subject: str, recordings: list[WristRecording], cfg, sensor: dict | None = None) -> dict:
    """The subject's wrist tremor (schema ``tremor-wrist/1``, docs/tremor.md); ``cfg`` a
    ``TremorIdentificationConfig``, ``sensor`` what subject.yaml says of the sensor (id, segment).
    DataError naming the file where a recording cannot be analysed."""
    analyses = [analyse_recording(r, cfg) for r in recordings]
    per_rec = []
    for a in analyses:
        r = a.rec
        per_rec.append({
            "recording": r.name, "task": r.task, "take": r.take, "duration_s": round(len(r.t) / r.rate_hz, 3),
            "rate_hz": r.rate_hz, "gravity_cue": r.acc_m_s2 is not None,
            **summarise([a], cfg), "windows": [asdict(w) for w in a.windows],
        })  # fmt: skip
    return {
        "schema": SCHEMA,
        "subject": subject,
        "source": "wrist",
        "sensor": sensor or {},
        "band_hz": list(cfg.band_hz),
        "window_s": cfg.wrist.window_s,
        "gravity_cue": all(r.acc_m_s2 is not None for r in recordings),
        **(summary := summarise(analyses, cfg)),
        "spectrum": subject_spectrum(analyses, cfg, summary["from_windows"]),
        "recordings": per_rec,
        "config": asdict(cfg),
    }
