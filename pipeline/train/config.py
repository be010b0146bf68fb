"""Typed configuration of the training stage (``train:`` in params.yaml, ``conf/train/default.yaml``),
the tremor axes a case names (``case_axes``) and the subjects and reference files a case trains on
(``training_subjects``, ``reference_files``).

``training_params(params)`` types, once, every section a training run reads (``train``, ``agent``,
``sim``, ``data.subjects``) into ``TrainingParams``; the training code takes that, never the dict."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.agent.config import TD7Config
from pipeline.arm import JOINTS
from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.sim.env_config import ASSIGNMENTS, SimParts, sim_parts
from pipeline.sim.references import has_references

log = logging.getLogger(__name__)


@dataclass
class TrainConfig:
    """How long and how the TD7 agents of one tremor case are trained.

    Every seed of ``seeds`` trains its own agent on its own environment copies, all of them in one
    process as one batched computation. Step counts are per seed, environment steps summed over the
    vector environment's copies (one vector step of ``num_envs`` copies = ``num_envs`` environment
    steps).
    """

    seeds: list[int]
    """Training seeds, one agent each (its environments, initial weights, noise and replay sampling)."""
    steps: int
    """Training budget per seed, environment steps."""
    num_envs: int
    """Environment copies stepped together (each on its own reference recording and randomisation)."""
    checkpoint_every: int
    """Full training state written to ``checkpoints/<case>/`` every this many environment steps."""
    log_every: int
    """dvclive metrics and the progress bar refresh every this many environment steps."""
    threads: int
    """torch intra-op threads (measured: 1 is fastest for these small networks on a shared 2-core CPU)."""
    device: str
    """auto (CUDA when present, else CPU), cpu or cuda."""
    subjects: Any
    """Subjects whose ``processed/reference/<subject>.parquet`` are trained on (and evaluated on): a
    list of names (empty = ``data.subjects``; the shipped subject without tremor by default), or
    ``auto``: the patient's own movements (``sim.tremor.patient``) where its reference table has
    recordings (upper-arm and forearm sensors and movement recordings), else the first of
    ``fallback_subjects`` that ``data.subjects`` lists (``training_subjects``)."""
    fallback_subjects: list[str]
    """``subjects: auto`` without the patient's own references (a wrist-only patient, or no patient's
    tremor): the paper's recordings where they were imported (``make import-endrei``, and endrei2025
    added to ``data.subjects``), else the shipped virtual_01."""
    reference_dir: str
    """Directory holding the reference trajectories."""
    ranges: str
    """Domain-randomisation ranges used while training (``train`` or ``test``, docs/model.md §4)."""
    assignment: str
    """How recordings are given to the environment copies (``sim.env.assignment``'s values). With
    ``cyclic`` every seed's copy i plays the same recordings in the same order, so the seeds'
    episodes end at the same steps and TD7's update bursts, which follow episode ends, coincide:
    one batched update serves every seed. With ``random`` each seed draws its own recordings and
    the bursts fall apart (measured: 2.5 × the batched updates for three seeds)."""
    teacher: str
    """A baseline whose actions at the states the agent visits are stored beside them, for the
    agent's behaviour-cloning term (``agent.bc_weight``), and which acts during the warm-up
    (``agent.start_steps``): ``none``, ``oracle`` (privileged: the coming step's tremor torque and
    the true geometry; a teacher in simulation only), ``classical``, ``predictive``, or ``baseline``
    (the observation mode's own: classical with the sensor observation, predictive with the paper one)."""
    teacher_drift_weight: float
    """The oracle teacher's slow-torque balance β (``OracleController``)."""
    generic_baseline: bool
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


def train_config(params: dict[str, Any], source: str | Path = "params.yaml") -> TrainConfig:
    """The typed ``train`` section, with its values checked."""
    cfg = typed(TrainConfig, section(params, "train", source), source, "train")
    if cfg.steps < 1 or cfg.num_envs < 1 or cfg.checkpoint_every < 1 or cfg.log_every < 1 or cfg.threads < 1:
        raise ConfigError(source, "train.steps, num_envs, checkpoint_every, log_every and threads must be >= 1")
    if not cfg.seeds or len(set(cfg.seeds)) != len(cfg.seeds):
        raise ConfigError(source, f"train.seeds must be a non-empty list of distinct integers, got {list(cfg.seeds)}")
    if cfg.assignment not in ASSIGNMENTS:
        raise ConfigError(source, f"train.assignment must be one of {list(ASSIGNMENTS)}, got {cfg.assignment!r}")
    if cfg.subjects != AUTO_SUBJECTS and not (isinstance(cfg.subjects, list) and all(isinstance(x, str) for x in cfg.subjects)):
        raise ConfigError(source, f"train.subjects must be a list of subject names or {AUTO_SUBJECTS!r}, got {cfg.subjects!r}")
    if cfg.teacher not in TEACHERS:
        raise ConfigError(source, f"train.teacher must be one of {list(TEACHERS)}, got {cfg.teacher!r}")
    return cfg


@dataclass
class TrainingParams:
    """The sections of params.yaml that a training run reads, typed and checked (``training_params``)."""

    train: TrainConfig
    agent: TD7Config
    sim: SimParts
    data_subjects: list[str]  # ``data.subjects``: the subjects the pipeline processes
    source: str  # the file they were read from, named by errors found later


def training_params(params: dict[str, Any], source: str | Path = "params.yaml") -> TrainingParams:
    """``TrainingParams`` from the whole params.yaml ``params``; ConfigError naming ``source`` for a
    missing, unknown or impossible value."""
    p = TrainingParams(
        train=train_config(params, source),
        agent=typed(TD7Config, section(params, "agent", source), source, "agent"),
        sim=sim_parts(section(params, "sim", source), source),
        data_subjects=[str(s) for s in section(params, "data.subjects", source)],
        source=str(source),
    )
    if p.train.teacher != "none" and p.sim.env.residual != "none":
        raise ConfigError(source, f"train.teacher {p.train.teacher!r} cannot label a residual policy's actions "
                          f"(sim.env.residual {p.sim.env.residual!r}): set train.teacher=none")
    return p


def training_subjects(p: TrainingParams, root: Path = Path(".")) -> list[str]:
    """The subjects whose references are trained and evaluated on: ``train.subjects`` (empty:
    ``data.subjects``), or for ``auto`` the patient's own (``sim.tremor.patient``, where
    ``sim.tremor`` uses a patient's tremor and its reference table has recordings), else the first
    of ``train.fallback_subjects`` in ``data.subjects``. DataError naming the patient's reference
    file where it is missing; ConfigError where nothing is left."""
    cfg, data, source = p.train, p.data_subjects, p.source
    if cfg.subjects != AUTO_SUBJECTS:
        subjects = list(cfg.subjects) or data
        if not subjects:
            raise ConfigError(source, "no subjects to train on (train.subjects and data.subjects are empty)")
        return subjects
    tremor = p.sim.physics.tremor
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


def reference_files(p: TrainingParams, root: Path = Path(".")) -> list[Path]:
    """``<reference_dir>/<subject>.parquet`` for the ``training_subjects``."""
    return [root / p.train.reference_dir / f"{s}.parquet" for s in training_subjects(p, root)]
