"""The configuration as ``conf/`` ships it, for tests: typed sections, the nominal body, and
sections with a few values changed (``pipeline.config.from_conf`` is the one source of defaults)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

from pipeline.agent.config import TD7Config
from pipeline.config import from_conf, shipped
from pipeline.sim.env_config import SimParts, sim_parts

T = TypeVar("T")

SIM = sim_parts(None)
PHYSICS = SIM.physics
I_NOMINAL, D_NOMINAL, K_NOMINAL = PHYSICS.anatomy.matrices()
NOMINAL = (I_NOMINAL, D_NOMINAL, K_NOMINAL)
MAX_TREMOR_TORQUE = np.asarray(PHYSICS.tremor.max_torque, dtype=float)  # N·m per axis
HAND_LENGTH = PHYSICS.body.hand_length  # m


def overlay(base: dict[str, Any], changes: dict[str, Any] | None) -> dict[str, Any]:
    """``base`` with the nested mapping ``changes`` written over it (lists and values replace)."""
    out = dict(base)
    for key, value in (changes or {}).items():
        out[key] = overlay(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def sim_section(changes: dict[str, Any] | None = None, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The shipped ``sim`` section (with Hydra ``overrides``) and ``changes`` written over it."""
    return overlay(shipped("sim", overrides), changes)


def sim_config(changes: dict[str, Any] | None = None, overrides: Sequence[str] = ()) -> SimParts:
    """``sim_section(changes, overrides)``, typed."""
    return sim_parts(sim_section(changes, overrides))


def config(cls: type[T], dotted: str, overrides: Sequence[str] = (), **changes: Any) -> T:
    """Section ``dotted`` as shipped (with Hydra ``overrides``), typed as ``cls``, with ``changes``."""
    return dataclasses.replace(from_conf(cls, dotted, overrides), **changes) if changes else from_conf(cls, dotted, overrides)


def td7_config(**changes: Any) -> TD7Config:
    """The original TD7's hyper-parameters (conf/agent/td7.yaml) with ``changes``."""
    return config(TD7Config, "agent", ["agent=td7"], **changes)
