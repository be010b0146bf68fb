"""The physics section of the configuration (``sim`` in params.yaml, less H5's ``sim.env``).

``load_physics()`` returns a typed ``PhysicsConfig``: step ``dt`` (s), body, nominal anatomy,
tremor, randomisation ranges (train/test) and the actuator layout (``sim.exo``, chosen by the Hydra
group ``sim/exo``: paper, paper_plus, ...). Unknown keys are rejected.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.config import PARAMS_FILE, load_params, section, typed
from pipeline.body import AnatomyConfig, BodyConfig
from pipeline.errors import ConfigError
from pipeline.sim.exo import CableExo, ExoLayoutConfig
from pipeline.sim.randomisation import RandomisationConfig
from pipeline.sim.tremor import TremorConfig, TremorGenerator

#: Keys of the ``sim`` section owned by other configs (the environment's).
OTHER_KEYS = ("env",)


@dataclass
class PhysicsConfig:
    dt: float  # s, control and simulation step (40 Hz)
    body: BodyConfig
    anatomy: AnatomyConfig
    tremor: TremorConfig
    randomisation: RandomisationConfig
    exo: ExoLayoutConfig


def physics_config(sim: dict[str, Any], source: str | Path = PARAMS_FILE) -> PhysicsConfig:
    """Typed, validated physics config from a ``sim`` mapping (its ``env`` key is the environment's).

    Unknown keys, wrong types and impossible values (reversed ranges, non-symmetric matrices, bad
    layouts, dt <= 0) raise ConfigError naming the file and the key.
    """
    values = {k: v for k, v in (sim or {}).items() if k not in OTHER_KEYS}
    try:
        cfg = typed(PhysicsConfig, values, source, "sim")
        if cfg.dt <= 0:
            raise ValueError(f"dt must be > 0 s, got {cfg.dt}")
        cfg.anatomy.matrices()
        TremorGenerator(cfg.tremor)
        CableExo(cfg.exo, cfg.body.hand_length)
    except ValueError as exc:
        raise ConfigError(source, f"invalid configuration sim: {exc}") from None
    return cfg


def load_physics(path: str | Path = PARAMS_FILE) -> PhysicsConfig:
    """``PhysicsConfig`` from params.yaml."""
    return physics_config(section(load_params(path), "sim", path), path)
