"""Typed configuration of the training stage (``train:`` in params.yaml, ``conf/train/default.yaml``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field


@dataclass
class TrainConfig:
    """How long and how a TD7 agent is trained for one tremor case.

    Step counts are environment steps summed over the vector environment's copies
    (one vector step of ``num_envs`` copies = ``num_envs`` environment steps).
    """

    steps: int = 120_000
    """Training budget, environment steps."""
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
    subjects: list[str] = field(default_factory=list)
    """Subjects whose ``processed/reference/<subject>.parquet`` are trained on; empty = ``data.subjects``."""
    reference_dir: str = "processed/reference"
    """Directory holding the reference trajectories."""
    ranges: str = "train"
    """Domain-randomisation ranges used while training (``train`` or ``test``, model-facts §4)."""


#: Fields that do not change what is computed: a checkpoint written under other values resumes.
RESUMABLE_FIELDS: frozenset[str] = frozenset({"steps", "checkpoint_every", "log_every", "threads", "device"})


def as_dict(cfg: TrainConfig) -> dict:
    return dataclasses.asdict(cfg)
