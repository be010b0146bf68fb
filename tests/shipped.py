"""The configuration as ``conf/`` ships it, for tests: typed sections, the nominal body, and
sections with a few values changed (``pipeline.config.from_conf`` is the one source of defaults)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

from pipeline.agent.config import TD7Config
from pipeline.body import AnatomyConfig, BodyConfig
from pipeline.config import from_conf, overlay, shipped
from pipeline.evaluate.config import EvaluateConfig
from pipeline.sim.env_config import EnvConfig, sim_parts, sim_with
from pipeline.sim.observation import ObservationConfig
from pipeline.sim.physics import PhysicsConfig
from pipeline.sim.randomisation import RandomisationConfig, RandomisationRanges
from pipeline.sim.reward import RelativeRewardConfig, RewardConfig
from pipeline.sim.reward_paper import PaperRewardConfig
from pipeline.sim.tremor import TremorConfig
from pipeline.study.config import StudyConfig
from pipeline.train.config import TrainConfig

T = TypeVar("T")

PHYSICS = sim_with().physics
I_NOMINAL, D_NOMINAL, K_NOMINAL = PHYSICS.anatomy.matrices()
NOMINAL = (I_NOMINAL, D_NOMINAL, K_NOMINAL)
MAX_TREMOR_TORQUE = np.asarray(PHYSICS.tremor.max_torque, dtype=float)  # N·m per axis
HAND_LENGTH = PHYSICS.body.hand_length  # m


def sim_changed(changes: dict[str, Any] | None = None, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The shipped ``sim`` section's dict (with Hydra ``overrides``) with ``changes`` written over it."""
    return overlay(shipped("sim", overrides), changes)


def _config(cls: type[T], dotted: str, overrides: Sequence[str] = (), **changes: Any) -> T:
    """Section ``dotted`` as shipped (with Hydra ``overrides``), typed as ``cls``, with ``changes``."""
    return dataclasses.replace(from_conf(cls, dotted, overrides), **changes) if changes else from_conf(cls, dotted, overrides)


def td7_config(**changes: Any) -> TD7Config:
    """The original TD7's hyper-parameters (conf/agent/td7.yaml) with ``changes``."""
    return _config(TD7Config, "agent", ["agent=td7"], **changes)


#: Where each configuration class lives in the composed configuration.
SECTIONS: dict[type, str] = {
    AnatomyConfig: "sim.anatomy", BodyConfig: "sim.body", EnvConfig: "sim.env",
    ObservationConfig: "sim.env.observation", RewardConfig: "sim.env.reward",
    RelativeRewardConfig: "sim.env.reward.relative", PaperRewardConfig: "sim.env.reward.paper",
    TremorConfig: "sim.tremor", RandomisationConfig: "sim.randomisation",
    RandomisationRanges: "sim.randomisation.train", EvaluateConfig: "evaluate", TrainConfig: "train",
    StudyConfig: "study",
}


def shipped_config(cls: type[T], overrides: Sequence[str] = (), **changes: Any) -> T:
    """``cls``'s section as shipped (``SECTIONS``; the physics: ``sim`` less ``env``), with ``changes``."""
    if cls is PhysicsConfig:
        base = sim_parts(shipped("sim", overrides)).physics
        return dataclasses.replace(base, **changes) if changes else base  # type: ignore[return-value]
    return _config(cls, SECTIONS[cls], overrides, **changes)
