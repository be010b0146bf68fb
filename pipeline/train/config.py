"""Typed configuration of the training stage (``train:`` in params.yaml, ``conf/train/default.yaml``),
the tremor axes a case names (``case_axes``) and the subjects and reference files a case trains on
(``training_subjects``, ``reference_files``)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.arm import JOINTS
from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.sim.references import has_references
from pipeline.sim.tremor import TremorConfig

log = logging.getLogger(__name__)


@dataclass
class TrainConfig:
    """How long and how the TD7 agents of one tremor case are trained.

    Every seed of ``seeds`` trains its own agent on its own environment copies, all of them in one
    process as one batched computation. Step counts are per seed, environment steps summed over the
    vector environment's copies (one vector step of ``num_envs`` copies = ``num_envs`` environment
    steps).
    """

    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    """Training seeds, one agent each (its environments, initial weights, noise and replay sampling)."""
    steps: int = 120_000
    """Training budget per seed, environment steps."""
    num_envs: int = 16
    """Environment copies stepped together (each on its own reference recording and randomisation)."""
    checkpoint_every: int = 20_000
    """Full training state written to ``checkpoints/<case>/`` every this many environment steps."""
    log_every: int = 4_000
    """dvclive metrics and the progress bar refresh every this many environment steps."""
    threads: int = 1
    """torch intra-op threads (measured: 1 is fastest for these small networks on a shared 2-core CPU)."""
    device: str = "auto"
    """auto (CUDA when present, else CPU), cpu or cuda."""
    subjects: Any = field(default_factory=lambda: ["virtual_01"])
    """Subjects whose ``processed/reference/<subject>.parquet`` are trained on (and evaluated on): a
    list of names (empty = ``data.subjects``; the shipped subject without tremor by default), or
    ``auto``: the patient's own movements (``sim.tremor.patient``) where its reference table has
    recordings (upper-arm and forearm sensors and movement recordings), else the first of
    ``fallback_subjects`` that ``data.subjects`` lists (``training_subjects``)."""
    fallback_subjects: list[str] = field(default_factory=lambda: ["endrei2025", "virtual_01"])
    """``subjects: auto`` without the patient's own references (a wrist-only patient, or no patient's
    tremor): the paper's recordings where they were imported (``make import-endrei``, and endrei2025
    added to ``data.subjects``), else the shipped virtual_01."""
    reference_dir: str = "processed/reference"
    """Directory holding the reference trajectories."""
    ranges: str = "train"
    """Domain-randomisation ranges used while training (``train`` or ``test``, docs/model.md §4)."""
    assignment: str = "cyclic"
    """How recordings are given to the environment copies (``sim.env.assignment``'s values). With
    ``cyclic`` every seed's copy i plays the same recordings in the same order, so the seeds'
    episodes end at the same steps and TD7's update bursts, which follow episode ends, coincide:
    one batched update serves every seed. With ``random`` each seed draws its own recordings and
    the bursts fall apart (measured: 2.5 × the batched updates for three seeds)."""
    teacher: str = "oracle"
    """A baseline whose actions at the states the agent visits are stored beside them, for the
    agent's behaviour-cloning term (``agent.bc_weight``), and which acts during the warm-up
    (``agent.start_steps``): ``none``, ``oracle`` (privileged: the coming step's tremor torque and
    the true geometry; a teacher in simulation only), ``classical``, ``predictive``, or ``baseline``
    (the observation mode's own: classical with the sensor observation, predictive with the paper one)."""
    teacher_drift_weight: float = 0.05
    """The oracle teacher's slow-torque balance β (``OracleController``)."""
    generic_baseline: bool = False
    """With a patient's tremor (``sim.tremor.source: patient``): also train every seed on the generic
    tremor ranges, in the same batch (``models/<case>/generic/seed_<s>/``), the baseline that the
    evaluation's ``td7_generic`` controller runs on the patient's tremor (experiment=patient)."""


#: ``train.subjects`` resolved per patient (``TrainConfig.subjects``).
AUTO_SUBJECTS = "auto"
TEACHERS = ("none", "oracle", "classical", "predictive", "baseline")

#: Fields that do not change what is computed: a checkpoint written under other values resumes.
RESUMABLE_FIELDS: frozenset[str] = frozenset({"steps", "checkpoint_every", "log_every", "threads", "device"})


def as_dict(cfg: TrainConfig) -> dict:
    return dataclasses.asdict(cfg)


def case_axes(case: str) -> np.ndarray:
    """Joint indices of a case string such as ``SAA-EFE``; ConfigError for an unknown axis."""
    names = case.split("-")
    unknown = [n for n in names if n not in JOINTS]
    if not case or unknown or len(set(names)) != len(names):
        raise ConfigError("params.yaml", f"case {case!r}: tremor axes must be distinct names of {list(JOINTS)} joined by '-'")
    return np.array([JOINTS.index(n) for n in names])


def training_subjects(cfg: TrainConfig, params: dict[str, Any], root: Path = Path("."), source: str | Path = "params.yaml") -> list[str]:
    """The subjects whose references are trained and evaluated on: ``train.subjects`` (empty:
    ``data.subjects``), or for ``auto`` the patient's own (``sim.tremor.patient``, where
    ``sim.tremor`` uses a patient's tremor and its reference table has recordings), else the first
    of ``train.fallback_subjects`` in ``data.subjects``. DataError naming the patient's reference
    file where it is missing; ConfigError where nothing is left."""
    data = list(section(params, "data.subjects", source))
    if cfg.subjects != AUTO_SUBJECTS:
        subjects = list(cfg.subjects) or data
        if not subjects:
            raise ConfigError(source, "no subjects to train on (train.subjects and data.subjects are empty)")
        return subjects
    tremor = typed(TremorConfig, (params.get("sim") or {}).get("tremor"), source, "sim.tremor")
    patient = tremor.patient if "patient" in (tremor.source, tremor.test_source) else ""
    if patient and has_references(root / cfg.reference_dir / f"{patient}.parquet"):
        return [patient]
    fallback = [s for s in cfg.fallback_subjects if s in data]
    if not fallback:
        raise ConfigError(source, f"train.subjects auto: {'no patient' if not patient else patient + ' has no references'} and "
                                  f"none of train.fallback_subjects {list(cfg.fallback_subjects)} is in data.subjects {data}")
    log.info("train.subjects auto: %s's references (%s)", fallback[0],
             f"{patient} has no arm sensors or movement recordings" if patient else "no patient's tremor")
    return fallback[:1]


def reference_files(cfg: TrainConfig, params: dict[str, Any], root: Path = Path(".")) -> list[Path]:
    """``<reference_dir>/<subject>.parquet`` for the ``training_subjects``."""
    return [root / cfg.reference_dir / f"{s}.parquet" for s in training_subjects(cfg, params, root)]
