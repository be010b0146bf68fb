"""Parkinsonian tremor torque: two harmonics plus Gaussian noise (docs/model.md §4).

Per affected axis i (joint order ``pipeline.arm.JOINTS``), sampled at t_k = k·dt (s), k = 0…T−1::

    s_i(t) = A1_i·sin(2π f1 t + φ1_i) + A2_i·sin(2π f2 t + φ2_i) + σ·rms_i·n_i(t),   n ~ N(0, 1)
    τ_i(t) = amplitude · max_torque_i · s_i(t) / max_k |s_i(t_k)|                     (N·m)

A1, A2 are linear gains from the harmonic levels in dB (A = 10^(dB/20), A1 ∈ [−5, 0] dB,
A2 ∈ [−20, −10] dB), ``rms_i`` the RMS of the two harmonics and σ = ``TremorConfig.noise_std``.
Normalisation is to unit peak over the episode, so the largest tremor torque on an axis is exactly
``amplitude × max_torque`` (N·m). One (f1, f2) and amplitude per episode, shared by the axes; levels
and phases are per axis. Axes outside ``mask`` are zero. The noise is drawn for all 7 axes whatever
the mask, so the same rng gives the same tremor on an axis in every case and for every controller
(paired evaluation). There is no random sign per sample (docs/model.md §8.2): the signal is periodic.

Where the episode has an amplitude modulation (depth d > 0: a wrist patient's, below), every
axis's s_i is multiplied by ``1 + d·sin(2π f_m t + ψ)`` (one f_m and ψ per episode) before the
normalisation. With ``normalise="fundamental"`` (a wrist patient's tremor) the normalisation is
to the fundamental instead of the peak: τ_i = amplitude · max_torque_i · axis_scale_i · s_i / A1_i,
so the fundamental's torque amplitude is exactly amplitude × max_torque_i × axis_scale_i (N·m,
times the modulation).

Source (``TremorConfig.source``, and ``test_source`` for the test ranges where it is set):
``generic`` draws the episodes from ``sim.randomisation``;
``patient`` draws them around a subject's identified tremor (``processed/tremor/<patient>.json``,
docs/tremor.md): ``PatientTremor`` holds what is used, ``pipeline.sim.randomisation.patient_ranges``
the ranges, and ``axis_scale`` [7] scales each axis's torque to the patient's
(``TremorGenerator(config, axis_scale, normalise)``). From the joint path (schema ``tremor/1``)
the axes and each axis's peak torque are the identified ones. From the wrist path (schema
``tremor-wrist/1``: one wrist or hand sensor, no joint angles) the frequency, harmonic,
amplitude and modulation are the sensor's; the axes are ``patient_axes`` (empty: the case's,
``sim.env.tremor_axes`` for case ``auto``) and ``pipeline.sim.wrist_rate.place_wrist_tremor``
sets each axis's fundamental torque so that the simulated sensor's angular rate has the recorded
amplitude. The case ``auto`` is the patient's tremor axes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from pipeline.arm import JOINTS, N_JOINTS

SOURCES = ("generic", "patient")
AUTO_CASE = "auto"  # the patient's identified tremor axes
#: The schema of the tremor stage's wrist-path document (pipeline.tremor.wrist.SCHEMA, the stages' contract).
WRIST_SCHEMA = "tremor-wrist/1"
#: How an episode's torque is scaled: its peak (generic, a joint-path patient) or its fundamental (a wrist patient).
NORMALISATIONS = ("peak", "fundamental")
#: The harmonic's level where the patient's tremor shows none (amplitude ratio to the fundamental).
DEFAULT_HARMONIC_RATIO = 0.1


@dataclass
class PatientSpread:
    """How far the episodes' tremor strays from the patient's identified one."""

    frequency_hz: float  # f1 within the dominant frequency ± this; f2 within the harmonic's ± twice it
    amplitude: list[float]  # [low, high] factor on the patient's torque
    harmonic_db: float  # the harmonic's level within the identified one ± this, dB
    modulation_depth: float  # the amplitude modulation's depth within the identified one ± this (wrist patient)
    modulation_hz: float  # ... its frequency within the identified one ± this, Hz


@dataclass
class TremorConfig:
    max_torque: list[float]  # N·m per axis, the peak at amplitude 1
    noise_std: float  # std of the white noise relative to the RMS of the two harmonics
    source: str  # generic (sim.randomisation) | patient (around the identified tremor)
    test_source: str  # the test ranges' source (evaluation); empty: ``source``
    patient: str  # subject whose <patient_dir>/<patient>.json the patient source uses
    patient_dir: str  # the tremor stage's outputs (relative to the working directory)
    patient_axes: str  # a wrist patient's tremor axes for case auto ('-'-joined); empty: sim.env.tremor_axes
    patient_train: PatientSpread
    patient_test: PatientSpread

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"tremor.source must be one of {', '.join(SOURCES)}, got {self.source!r}")
        if self.test_source not in ("", *SOURCES):
            raise ValueError(f"tremor.test_source must be empty or one of {', '.join(SOURCES)}, got {self.test_source!r}")
        if "patient" in (self.source, self.test_source) and not self.patient:
            raise ValueError("tremor.source or test_source is patient but tremor.patient names no subject")
        for name in ("patient_train", "patient_test"):
            spread = getattr(self, name)
            lo, hi = spread.amplitude
            if not (min(spread.frequency_hz, spread.harmonic_db, spread.modulation_depth, spread.modulation_hz) >= 0 and 0 < lo <= hi):
                raise ValueError(f"tremor.{name}: frequency_hz, harmonic_db, modulation_depth, modulation_hz >= 0 "
                                 f"and 0 < amplitude low <= high, got {spread}")
        if self.patient_axes:
            axis_mask(self.patient_axes)

    def source_for(self, ranges: str) -> str:
        """The source of the ``train``, ``test`` or ``beyond`` ranges' episodes (the evaluation's: not ``train``)."""
        return self.source if ranges == "train" else (self.test_source or self.source)

    def patient_file(self) -> Path:
        return Path(self.patient_dir) / f"{self.patient}.json"


@dataclass(frozen=True)
class WristRate:
    """A wrist-path patient's recorded tremor, what its simulated sensor is to show: the sensor's
    segment (``wrist`` or ``hand``), the fundamental's angular-rate amplitude (mean envelope, deg/s)
    and the harmonic's amplitude over the fundamental's in angular rate (None: no harmonic found)."""

    segment: str
    amplitude_deg_s: float
    harmonic_ratio_rate: float | None


@dataclass(frozen=True)
class PatientTremor:
    """What the simulation takes from a subject's identified tremor: tremor axes (JOINTS names),
    dominant and harmonic frequency (Hz), the torque's harmonic amplitude ratio, the torque per axis
    at amplitude factor 1 (N·m: the peak for the joint path, the fundamental's amplitude for a
    wrist patient), and the amplitude modulation (depth, Hz; 0: none). ``wrist``: a wrist
    patient's recorded rate, whose torque ``pipeline.sim.wrist_rate.place_wrist_tremor`` sets on
    the case's axes (until then ``torque_nm`` is empty)."""

    subject: str
    axes: tuple[str, ...]
    frequency_hz: float
    harmonic_hz: float
    harmonic_ratio: float
    torque_nm: dict[str, float]
    modulation_depth: float = 0.0
    modulation_hz: float = 0.0
    wrist: WristRate | None = None

    @property
    def case(self) -> str:
        return "-".join(self.axes)

    @property
    def normalise(self) -> str:
        """The generator's normalisation for this patient (``TremorGenerator``)."""
        return "fundamental" if self.wrist is not None else "peak"

    def axis_scale(self, max_torque: np.ndarray) -> np.ndarray:
        """[7] factor on ``max_torque`` giving the patient's torque on its axes (1 elsewhere)."""
        scale = np.ones(N_JOINTS)
        for axis, torque in self.torque_nm.items():
            scale[JOINTS.index(axis)] = torque / max_torque[JOINTS.index(axis)]
        return scale


def patient_tremor(doc: dict, path: str | Path = "tremor file", axes: str = "") -> PatientTremor:
    """``PatientTremor`` from the tremor stage's JSON document (docs/tremor.md): the joint path's
    (schema tremor/1, also where it holds a wrist section), else the wrist path's (tremor-wrist/1,
    placed on ``axes`` or, empty, on the case's); ValueError naming ``path`` where it holds no tremor."""
    if doc.get("schema") == WRIST_SCHEMA:
        return wrist_patient_tremor(doc, path, axes)
    axes_found = tuple(doc.get("axes") or ())
    if not axes_found:
        raise ValueError(f"{path}: no tremor found for subject {doc.get('subject')!r}, nothing to simulate")
    joints = doc["joints"]
    f0 = float(doc["dominant_hz"])
    harmonics = [(joints[a]["harmonic_hz"], joints[a]["torque_harmonic_ratio"]) for a in axes_found
                 if joints[a].get("harmonic_hz") and joints[a].get("torque_harmonic_ratio") is not None]  # fmt: skip
    fh = float(np.mean([h for h, _ in harmonics])) if harmonics else 2 * f0
    ratio = float(np.mean([r for _, r in harmonics])) if harmonics else DEFAULT_HARMONIC_RATIO
    return PatientTremor(str(doc.get("subject")), axes_found, f0, fh, ratio, {a: float(joints[a]["torque_peak_nm"]) for a in axes_found})


def wrist_patient_tremor(doc: dict, path: str | Path = "tremor file", axes: str = "") -> PatientTremor:
    """``PatientTremor`` of a wrist-path document (schema tremor-wrist/1): frequency, harmonic,
    modulation (depth where a modulation frequency was measured, else none) and the recorded
    angular-rate amplitude; the torque is placed later (``place_wrist_tremor``)."""
    if not doc.get("tremor"):
        raise ValueError(f"{path}: {doc.get('status', 'no tremor found')} for subject {doc.get('subject')!r}, nothing to simulate")
    f0 = float(doc["frequency_hz"])
    modulation_hz = float(doc.get("modulation_hz") or 0.0)
    depth = float(doc.get("modulation_depth") or 0.0) if modulation_hz > 0 else 0.0
    rate = WristRate(str((doc.get("sensor") or {}).get("segment") or "wrist"), float(doc["amplitude_deg_s"]["mean"]),
                     doc.get("harmonic_ratio_rate"))  # fmt: skip
    return PatientTremor(subject=str(doc.get("subject")), axes=tuple(axes.split("-")) if axes else (), frequency_hz=f0,
                         harmonic_hz=float(doc.get("harmonic_hz") or 2 * f0), harmonic_ratio=DEFAULT_HARMONIC_RATIO,
                         torque_nm={}, modulation_depth=depth, modulation_hz=modulation_hz, wrist=rate)  # fmt: skip


def load_patient_tremor(config: TremorConfig) -> PatientTremor | None:
    """The patient's tremor where ``config.patient`` names one and ``source`` or ``test_source`` is
    patient (None otherwise); ValueError naming the file when it is missing or holds no tremor."""
    if "patient" not in (config.source, config.test_source) or not config.patient:
        return None
    path = config.patient_file()
    if not path.exists():
        raise ValueError(f"{path}: not found (sim.tremor.source is patient: run the tremor stage for {config.patient!r})")
    return patient_tremor(json.loads(path.read_text()), path, config.patient_axes)


def resolve_case(case: str, patient: PatientTremor | None, default_axes: str = "") -> str:
    """``case`` itself, or for ``auto`` the patient's tremor axes (a wrist patient without
    ``patient_axes``: ``default_axes``, the environment's ``sim.env.tremor_axes``)."""
    if case != AUTO_CASE:
        return case
    if patient is None:
        raise ValueError("case 'auto' needs sim.tremor.source: patient (the identified tremor axes)")
    if not patient.axes and patient.wrist is not None and default_axes:
        return default_axes
    return patient.case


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
    modulation_depth: float = 0.0  # d of the amplitude modulation 1 + d·sin(2π f_m t + ψ); 0: none
    modulation_hz: float = 0.0  # f_m, Hz
    modulation_phase: float = 0.0  # ψ, rad


def axis_mask(axes: str | Sequence[str]) -> np.ndarray:
    """Bool [7] tremor-axis mask from a case name ('SAA-EFE') or a list of joint names."""
    names = axes.split("-") if isinstance(axes, str) else list(axes)
    unknown = [a for a in names if a not in JOINTS]
    if unknown or not names:
        raise ValueError(f"unknown tremor axes {unknown or names!r}; expected names from {JOINTS}")
    return np.isin(np.array(JOINTS), names)


class TremorGenerator:
    """Generates whole-episode tremor torque sequences [T, 7] in N·m (see module docstring)."""

    def __init__(self, config: TremorConfig, axis_scale: np.ndarray | None = None, normalise: str = "peak"):
        if normalise not in NORMALISATIONS:
            raise ValueError(f"tremor normalisation must be one of {', '.join(NORMALISATIONS)}, got {normalise!r}")
        self.config = config
        self.normalise = normalise
        self.max_torque = np.asarray(self.config.max_torque, dtype=float)
        if self.max_torque.shape != (N_JOINTS,):
            raise ValueError(f"tremor.max_torque needs {N_JOINTS} values, got {self.max_torque.shape}")
        #: per-axis factor on max_torque (the patient's torque; ones for the generic source)
        self.axis_scale = np.ones(N_JOINTS) if axis_scale is None else np.asarray(axis_scale, dtype=float)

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
        if params.modulation_depth > 0:
            s *= 1.0 + params.modulation_depth * np.sin(2 * np.pi * params.modulation_hz * t + params.modulation_phase)
        if self.normalise == "fundamental":
            s /= a1
        else:
            s /= np.maximum(np.abs(s).max(axis=0), 1e-12)
        return s * (params.amplitude * self.max_torque * self.axis_scale * np.asarray(mask, dtype=float))
