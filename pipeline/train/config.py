"""Typed configuration of the training stage (``train:`` in params.yaml, ``conf/train/default.yaml``),
the tremor axes a case names (``case_axes``) and the reference files a case trains on (``reference_files``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.arm import JOINTS
from pipeline.config import section
from pipeline.errors import ConfigError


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
    subjects: list[str] = field(default_factory=lambda: ["virtual_01"])
    """Subjects whose ``processed/reference/<subject>.parquet`` are trained on; empty = ``data.subjects``
    (the shipped subject without tremor by default; the tremor subject feeds ``experiment=patient``)."""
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
    generic_baseline: bool = False
    """With a patient's tremor (``sim.tremor.source: patient``): also train every seed on the generic
    tremor ranges, in the same batch (``models/<case>/generic/seed_<s>/``), the baseline that the
    evaluation's ``td7_generic`` controller runs on the patient's tremor (experiment=patient)."""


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


def reference_files(cfg: TrainConfig, params: dict[str, Any], root: Path = Path(".")) -> list[Path]:
    """``<reference_dir>/<subject>.parquet`` for ``train.subjects`` (or ``data.subjects``)."""
    subjects = list(cfg.subjects) or list(section(params, "data.subjects"))
    if not subjects:
        raise ConfigError("params.yaml", "no subjects to train on (train.subjects and data.subjects are empty)")
    return [root / cfg.reference_dir / f"{s}.parquet" for s in subjects]
