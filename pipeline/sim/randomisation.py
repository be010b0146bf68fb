"""Per-episode domain randomisation (docs/model.md §4): anatomy, actuators, tremor.

``sample_episode_params(rng, ranges, n_cables, nominal)`` draws one episode's physical parameters from
``RandomisationRanges`` (``sim.randomisation.train`` or ``.test`` in conf/sim/default.yaml). The
draws are made in a fixed order and never depend on the tremor mask, so one seed gives the same
episode in every tremor case and for every controller (paired evaluation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.arm import N_JOINTS
from pipeline.sim.anatomy import symmetric_scale
from pipeline.sim.tremor import PatientSpread, PatientTremor, TremorParams


@dataclass
class RandomisationRanges:
    """[low, high] of every randomised quantity (``sim.randomisation.<train|test|beyond>``)."""

    anatomy_scale: list[float]  # factor on every element of I, D, K (symmetric)
    precision: list[float]  # delivered / commanded force, per cable
    shift: list[float]  # m, |shift| per axis of each attachment point (random sign)
    f1: list[float]  # Hz, first tremor harmonic
    f2: list[float]  # Hz, second tremor harmonic
    amplitude: list[float]  # × the axis's maximum tremor torque
    a1_db: list[float]  # level of the first harmonic, dB
    a2_db: list[float]  # level of the second harmonic, dB
    modulation_depth: list[float]  # depth d of the tremor's amplitude modulation (0: none)
    modulation_hz: list[float]  # Hz, its frequency

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if len(value) != 2 or value[0] > value[1]:
                raise ValueError(f"randomisation range '{name}' must be [low, high] with low <= high, got {value}")


@dataclass
class RandomisationConfig:
    """Training, (out-of-distribution) testing and beyond-testing ranges: each set contains the one before."""

    train: RandomisationRanges
    test: RandomisationRanges
    beyond: RandomisationRanges


#: Draws of an episode's anatomy before its range is judged unable to give a positive definite one.
MAX_ANATOMY_DRAWS = 1000

#: The randomisation range sets, narrowest first (``RandomisationConfig``'s fields).
RANGE_SETS = ("train", "test", "beyond")


#: The deepest amplitude modulation drawn around a patient's (the envelope's trough stays above 0.1 of its mean).
MAX_MODULATION_DEPTH = 0.9


def patient_ranges(base: RandomisationRanges, patient: PatientTremor, spread: PatientSpread) -> RandomisationRanges:
    """``base`` with the tremor's ranges around the patient's: f1 = dominant ± spread, f2 = harmonic
    ± twice that, the harmonic's level (relative to the fundamental at 0 dB) the identified ratio ±
    ``harmonic_db``, amplitude the spread's factor (on the patient's torque, see
    ``PatientTremor.axis_scale``), and where the patient's tremor is modulated, its depth ±
    ``modulation_depth`` (within [0, 0.9]) and frequency ± ``modulation_hz``. Anatomy and actuator
    ranges stay ``base``'s."""
    w = spread.frequency_hz
    level = 20 * np.log10(max(patient.harmonic_ratio, 1e-3))
    depth, rate = patient.modulation_depth, patient.modulation_hz
    modulated = depth > 0 and rate > 0
    return RandomisationRanges(
        anatomy_scale=list(base.anatomy_scale),
        precision=list(base.precision),
        shift=list(base.shift),
        f1=[max(0.5, patient.frequency_hz - w), patient.frequency_hz + w],
        f2=[max(0.5, patient.harmonic_hz - 2 * w), patient.harmonic_hz + 2 * w],
        amplitude=list(spread.amplitude),
        a1_db=[0.0, 0.0],
        a2_db=[level - spread.harmonic_db, level + spread.harmonic_db],
        modulation_depth=[max(0.0, depth - spread.modulation_depth), min(MAX_MODULATION_DEPTH, depth + spread.modulation_depth)]
        if modulated else [0.0, 0.0],
        modulation_hz=[max(0.01, rate - spread.modulation_hz), rate + spread.modulation_hz] if modulated else [0.0, 0.0],
    )


@dataclass
class EpisodeParams:
    """One episode's physical parameters."""

    inertia: np.ndarray  # [7, 7] kg·m²
    damping: np.ndarray  # [7, 7] N·m·s/rad
    stiffness: np.ndarray  # [7, 7] N·m/rad
    precision: np.ndarray  # [n_cables] delivered / commanded force
    shifts: np.ndarray  # [n_cables, 3] m, attachment-point shift in the attachment body's frame
    tremor: TremorParams


def sample_episode_params(
    rng: np.random.Generator,
    ranges: RandomisationRanges,
    n_cables: int,
    nominal: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> EpisodeParams:
    """Draw one episode: anatomy, actuator precision and shifts, tremor frequencies/levels/phases,
    then, only where the ranges modulate the tremor (``modulation_depth`` above 0), the modulation's
    depth, frequency and phase (so that unmodulated ranges draw exactly what they always did).

    Element-wise factors can make a coupled matrix indefinite (the inertia's SAA-SEIR block first:
    none in 50,000 draws of the training ranges, 0.2 % of the test ranges', 2 % at ±15 %): such an
    anatomy is no arm, and its free motion diverges, so it is drawn again (up to ``MAX_ANATOMY_DRAWS``)."""
    for _ in range(MAX_ANATOMY_DRAWS):
        scale = symmetric_scale(rng, ranges.anatomy_scale, 3)
        inertia, damping, stiffness = (m * s for m, s in zip(nominal, scale))
        if all(np.linalg.eigvalsh(m).min() > 0 for m in (inertia, damping, stiffness)):
            break
    else:
        raise ValueError(f"randomisation range 'anatomy_scale' {ranges.anatomy_scale} gave no positive definite "
                         f"anatomy in {MAX_ANATOMY_DRAWS} draws")
    precision = rng.uniform(*ranges.precision, size=n_cables)
    shifts = rng.uniform(*ranges.shift, size=(n_cables, 3)) * rng.choice([-1.0, 1.0], size=(n_cables, 3))
    tremor = TremorParams(
        f1=float(rng.uniform(*ranges.f1)),
        f2=float(rng.uniform(*ranges.f2)),
        amplitude=float(rng.uniform(*ranges.amplitude)),
        a1_db=rng.uniform(*ranges.a1_db, size=N_JOINTS),
        a2_db=rng.uniform(*ranges.a2_db, size=N_JOINTS),
        phase1=rng.uniform(0.0, 2 * np.pi, size=N_JOINTS),
        phase2=rng.uniform(0.0, 2 * np.pi, size=N_JOINTS),
    )
    if ranges.modulation_depth[1] > 0:
        tremor.modulation_depth = float(rng.uniform(*ranges.modulation_depth))
        tremor.modulation_hz = float(rng.uniform(*ranges.modulation_hz))
        tremor.modulation_phase = float(rng.uniform(0.0, 2 * np.pi))
    return EpisodeParams(inertia, damping, stiffness, precision, shifts, tremor)
