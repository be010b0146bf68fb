"""Tremor of one subject from its recordings' full-rate joint angles (schema: docs/tremor.md).

Per recording and joint (angles in deg, ``pipeline.arm.MEASURED_JOINTS``), at the recording's rate:

* tremor band: zero-phase Butterworth band-pass ``band_hz`` (3–13 Hz); its variance is the band
  power (deg²);
* spectrum: Welch PSD (``welch_segment_s`` Hann segments, zero-padded to ``frequency_step_hz``) of
  the detrended angle; per subject the recordings' PSDs averaged, weighted by length;
* dominant frequency: the subject spectrum's peak in the band (parabolic interpolation on the dB
  scale), harmonic: its peak within ``harmonic_search_hz`` of twice that, with its amplitude ratio;
* amplitude: the Hilbert envelope of the fundamental (the detrended angle band-passed to the
  dominant frequency ± ``fundamental_halfwidth_hz``, corrected for the filter's gain there),
  averaged where the tremor is on (``spectral.active_mask``: above ``active_fraction`` of its 95th
  percentile, less ``active_erode_s`` at each edge), unbiased at any modulation depth up to 0.6;
  the envelope's own spread there is how the amplitude varies over the recording;
* torque: ``τ = I·q̈ + D·q̇ + K·q`` on the band-passed angles (rad), the body's I, D, K (N·m), its
  envelope's mean over the same samples, the 99th percentile of |τ| (the peak), and its
  harmonic's amplitude over its fundamental's (the simulation's harmonic level is the torque's).

A joint carries tremor when its amplitude is at least ``min_amplitude_deg`` and the spectrum's peak
stands ``min_peak_ratio`` above the band's median; otherwise it reports "no tremor found".
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import signal

from pipeline.arm import JOINTS, MEASURED_JOINTS
from pipeline.tremor.spectral import TooShort, active_mask, bandpass_sos, fundamental_envelope, spectral_peak
from pipeline.tremor.wrist import WristTremorConfig

SCHEMA = "tremor/1"


@dataclass
class TremorIdentificationConfig:
    """The ``tremor`` section of params.yaml (values: conf/tremor/default.yaml)."""

    band_hz: list[float]  # tremor band, Hz
    min_duration_s: float  # a recording shorter than this is an error, s
    welch_segment_s: float  # Welch segment length (shorter recordings: one segment), s
    frequency_step_hz: float  # spectrum grid (zero padding), Hz
    fundamental_halfwidth_hz: float  # half-width of the band around the dominant frequency, Hz
    harmonic_search_hz: float  # the harmonic is sought within this of twice the fundamental, Hz
    active_fraction: float  # tremor on: envelope above this × its 95th percentile ...
    active_erode_s: float  # ... less this at each edge of the stretches, s
    min_amplitude_deg: float  # smaller amplitudes are not tremor, deg
    min_peak_ratio: float  # the band's PSD peak over its median, at least
    spectrum_max_hz: float  # the JSON's spectrum runs from 0 to this, Hz
    envelope_step_s: float  # the JSON's per-recording envelope is sampled at this step, s
    wrist: WristTremorConfig  # the wrist path's own (pipeline/tremor/wrist.py)

    def problems(self) -> list[str]:
        lo, hi = self.band_hz
        out = [] if 0 < lo < hi else [f"band_hz must be [low, high] with 0 < low < high, got {self.band_hz}"]
        positive = ("min_duration_s welch_segment_s frequency_step_hz fundamental_halfwidth_hz harmonic_search_hz "
                    "min_peak_ratio spectrum_max_hz envelope_step_s").split()  # fmt: skip
        out += [f"{k} must be > 0, got {getattr(self, k)}" for k in positive if not getattr(self, k) > 0]
        if not 0 < self.active_fraction < 1:
            out.append(f"active_fraction must be in (0, 1), got {self.active_fraction}")
        if self.active_erode_s < 0:
            out.append(f"active_erode_s must be >= 0, got {self.active_erode_s}")
        if self.min_amplitude_deg < 0:
            out.append(f"min_amplitude_deg must be >= 0, got {self.min_amplitude_deg}")
        return out + self.wrist.problems()


@dataclass
class JointRecording:
    """What one recording says about one joint (deg, Hz, N·m)."""

    band_power_deg2: float
    amplitude_deg: float
    envelope_p10_deg: float
    envelope_p90_deg: float
    torque_amplitude_nm: float
    torque_peak_nm: float
    torque_harmonic_ratio: float | None  # the torque's harmonic over its fundamental (envelope means)
    envelope_deg: list[float]  # the fundamental's envelope every ``envelope_step_s``
    active_s: float  # time the envelope counts as active, s


def check_recording(n: int, fs: float, cfg: TremorIdentificationConfig) -> None:
    """TooShort where ``n`` samples at ``fs`` Hz cannot carry the band."""
    if not fs > 2.2 * cfg.band_hz[0]:
        raise TooShort(f"sample rate {fs:g} Hz is too low for the tremor band {cfg.band_hz} Hz")
    if n / fs < cfg.min_duration_s:
        raise TooShort(f"{n / fs:.2f} s long, the tremor identification needs at least {cfg.min_duration_s:g} s")


def spectrum(q_deg: np.ndarray, fs: float, cfg: TremorIdentificationConfig) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [F] Hz, Welch PSD [F, J] deg²/Hz) of the detrended angles [N, J]."""
    n = len(q_deg)
    nperseg = min(n, int(round(cfg.welch_segment_s * fs)))
    nfft = max(nperseg, int(2 ** np.ceil(np.log2(fs / cfg.frequency_step_hz))))
    f, p = signal.welch(q_deg, fs=fs, nperseg=nperseg, nfft=nfft, detrend="linear", axis=0)
    return f, p


def joint_torques(q_band_rad: np.ndarray, fs: float, inertia: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """τ [N, 5] N·m = I·q̈ + D·q̇ + K·q of band-passed measured-joint angles [N, 5] (rad); the wrist
    joints of the 7-joint model are taken as still."""
    n_meas = len(MEASURED_JOINTS)
    q = np.zeros((len(q_band_rad), len(JOINTS)))
    q[:, :n_meas] = q_band_rad
    qd = np.gradient(q, 1.0 / fs, axis=0)
    qdd = np.zeros_like(q)  # three-point second difference: within 1 % up to fs/20
    qdd[1:-1] = (q[2:] - 2 * q[1:-1] + q[:-2]) * fs**2
    qdd[0], qdd[-1] = qdd[1], qdd[-2]
    tau = qdd @ inertia.T + qd @ damping.T + q @ stiffness.T
    return tau[:, :n_meas]


def analyse_recording(
    q_deg: np.ndarray, fs: float, f0: np.ndarray, fh: np.ndarray, body: tuple[np.ndarray, np.ndarray, np.ndarray],
    cfg: TremorIdentificationConfig,
) -> list[JointRecording]:
    """Per joint of ``q_deg`` [N, 5] (deg): band power, the fundamental's envelope around ``f0`` [5]
    Hz (NaN: the band's centre), torque (its harmonic at ``fh`` [5] Hz, NaN: none). See the module
    docstring."""
    lo, hi = cfg.band_hz
    centred = q_deg - q_deg.mean(axis=0)
    band = signal.sosfiltfilt(bandpass_sos(lo, hi, fs), centred, axis=0, padtype="even")
    tau = joint_torques(np.deg2rad(band), fs, *body)
    step = max(1, int(round(cfg.envelope_step_s * fs)))
    out = []
    for j in range(q_deg.shape[1]):
        centre = f0[j] if np.isfinite(f0[j]) else 0.5 * (lo + hi)
        w = cfg.fundamental_halfwidth_hz
        env = fundamental_envelope(centred[:, j], centre, w, fs)
        active = active_mask(env, fs, cfg.active_fraction, cfg.active_erode_s)
        tau_env = np.abs(signal.hilbert(tau[:, j]))
        tau_h = None
        if np.isfinite(fh[j]) and fh[j] + w < 0.45 * fs:
            fund_tau = fundamental_envelope(tau[:, j], centre, w, fs)[active].mean()
            tau_h = float(fundamental_envelope(tau[:, j], fh[j], w, fs)[active].mean() / max(fund_tau, 1e-12))
        out.append(
            JointRecording(
                band_power_deg2=float(np.var(band[:, j])),
                amplitude_deg=float(env[active].mean()),
                envelope_p10_deg=float(np.percentile(env[active], 10)),
                envelope_p90_deg=float(np.percentile(env[active], 90)),
                torque_amplitude_nm=float(tau_env[active].mean()),
                torque_peak_nm=float(np.percentile(np.abs(tau[:, j]), 99)),
                torque_harmonic_ratio=tau_h,
                envelope_deg=[round(float(v), 4) for v in env[::step]],
                active_s=float(active.sum() / fs),
            )
        )
    return out


@dataclass
class RecordingAngles:
    """One recording's full-rate joint angles: [N, 5] deg (MEASURED_JOINTS) at ``rate_hz``."""

    name: str
    movement: str
    take: int
    rate_hz: float
    q_deg: np.ndarray


def identify(
    recordings: list[RecordingAngles],
    body: tuple[np.ndarray, np.ndarray, np.ndarray],
    cfg: TremorIdentificationConfig,
) -> dict:
    """The subject's tremor (the JSON document of docs/tremor.md, less ``subject`` and ``source``).

    ``body``: (I, D, K) [7, 7] of the subject's arm. Every recording must pass ``check_recording``
    (the caller names the file when it does not)."""
    lo, hi = cfg.band_hz
    spectra, weights = [], []
    grid = None
    for rec in recordings:
        f, p = spectrum(rec.q_deg, rec.rate_hz, cfg)
        grid = f if grid is None else grid
        spectra.append(np.stack([np.interp(grid, f, p[:, j]) for j in range(p.shape[1])], axis=1))
        weights.append(len(rec.q_deg) / rec.rate_hz)
    psd = np.average(np.stack(spectra), axis=0, weights=weights)  # [F, 5]

    joints = {}
    n_joints = len(MEASURED_JOINTS)
    f0, fh = np.full(n_joints, np.nan), np.full(n_joints, np.nan)
    peaks = []
    for j in range(n_joints):
        freq, peak = spectral_peak(grid, psd[:, j], lo, hi)
        in_band = psd[(grid >= lo) & (grid <= hi), j]
        ratio = peak / max(float(np.median(in_band)), 1e-30)
        h_freq, h_peak = spectral_peak(grid, psd[:, j], 2 * freq - cfg.harmonic_search_hz, 2 * freq + cfg.harmonic_search_hz)
        h_found = bool(np.isfinite(h_freq) and h_freq <= hi and h_peak > 0)
        f0[j], fh[j] = freq, h_freq if h_found else np.nan
        peaks.append((freq, peak, ratio, h_freq, h_peak, h_found))

    per_rec = [analyse_recording(r.q_deg, r.rate_hz, f0, fh, body, cfg) for r in recordings]
    axes = []
    for j, name in enumerate(MEASURED_JOINTS):
        freq, peak, ratio, h_freq, h_peak, h_found = peaks[j]
        rows = [p[j] for p in per_rec]
        active = np.array([r.active_s for r in rows])
        w = active / active.sum() if active.sum() > 0 else np.full(len(rows), 1.0 / len(rows))
        amplitude = float(np.dot(w, [r.amplitude_deg for r in rows]))
        tau_h = [(wi, r.torque_harmonic_ratio) for wi, r in zip(w, rows) if r.torque_harmonic_ratio is not None]
        entry = {
            "band_power_deg2": float(np.dot(weights, [r.band_power_deg2 for r in rows]) / np.sum(weights)),
            "dominant_hz": round(freq, 3),
            "peak_ratio": round(ratio, 2),
            "harmonic_hz": round(h_freq, 3) if h_found else None,
            "harmonic_ratio": round(float(np.sqrt(h_peak / peak)), 4) if h_found else None,
            "amplitude_deg": round(amplitude, 4),
            "amplitude_p10_deg": round(float(np.dot(w, [r.envelope_p10_deg for r in rows])), 4),
            "amplitude_p90_deg": round(float(np.dot(w, [r.envelope_p90_deg for r in rows])), 4),
            "torque_amplitude_nm": round(float(np.dot(w, [r.torque_amplitude_nm for r in rows])), 5),
            "torque_peak_nm": round(float(max(r.torque_peak_nm for r in rows)), 5),
            "torque_harmonic_ratio": round(sum(a * b for a, b in tau_h) / sum(a for a, _ in tau_h), 4) if tau_h else None,
        }
        reasons = []
        if amplitude < cfg.min_amplitude_deg:
            reasons.append(f"amplitude {amplitude:.2f} deg < {cfg.min_amplitude_deg:g} deg")
        if ratio < cfg.min_peak_ratio:
            reasons.append(f"spectral peak {ratio:.1f}x the band's median < {cfg.min_peak_ratio:g}x")
        entry["tremor"] = not reasons
        entry["status"] = "tremor" if not reasons else "no tremor found: " + "; ".join(reasons)
        if not reasons:
            axes.append(name)
        joints[name] = entry

    found = [joints[a] for a in axes]
    keep = grid <= cfg.spectrum_max_hz
    return {
        "schema": SCHEMA,
        "band_hz": list(cfg.band_hz),
        "axes": axes,
        "case": "-".join(axes) if axes else None,
        "dominant_hz": round(float(np.average([e["dominant_hz"] for e in found], weights=[e["amplitude_deg"] for e in found])), 3) if found else None,
        "joints": joints,
        "spectrum": {
            "frequency_hz": [round(float(v), 4) for v in grid[keep]],
            "psd_deg2_per_hz": {name: [float(f"{v:.4g}") for v in psd[keep, j]] for j, name in enumerate(MEASURED_JOINTS)},
        },
        "recordings": [
            {
                "recording": r.name, "movement": r.movement, "take": r.take, "duration_s": round(len(r.q_deg) / r.rate_hz, 3),
                "rate_hz": r.rate_hz, "envelope_step_s": cfg.envelope_step_s,
                "joints": {name: asdict(p[j]) for j, name in enumerate(MEASURED_JOINTS)},
            }  # fmt: skip
            for r, p in zip(recordings, per_rec)
        ],
        "config": asdict(cfg),
    }
