"""The environment's typed configuration: ``sim.env`` (``EnvConfig``) and the whole ``sim`` section (``sim_parts``).

``sim_parts(params["sim"])`` validates the section once and returns ``SimParts(env, physics)``
(``sim_section`` turns it back into the section's dict):
``env`` is conf/sim/env/default.yaml as an ``EnvConfig``, ``physics`` the rest of ``sim`` as a
``pipeline.sim.physics.PhysicsConfig``. Where each option acts: ``assignment`` and the seeding in
``pipeline.sim.vector_env``; ``reward`` in ``pipeline.sim.reward``; ``observation``
and ``slow_torque_hz`` in ``pipeline.sim.observation`` and ``pipeline.sim.plant``; ``action``,
``allocation_iterations``, ``axis_balance`` and ``residual*`` in ``pipeline.sim.actions``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.config import CONF_DIR, PARAMS_FILE, overlay, shipped, typed
from pipeline.errors import ConfigError
from pipeline.sim.baselines import BASELINE_OF_MODE, OBSERVATION_NEEDED
from pipeline.sim.observation import ObservationConfig
from pipeline.sim.physics import PhysicsConfig, physics_config
from pipeline.sim.reward import RewardConfig
from pipeline.sim.tremor import axis_mask

ASSIGNMENTS = ("random", "cyclic", "fixed")
ACTIONS = ("force", "torque")
RESIDUAL_BASES = ("none", *OBSERVATION_NEEDED, "baseline")  # baseline: the observation mode's own


@dataclass
class EnvConfig:
    """``sim.env`` (conf/sim/env/default.yaml)."""

    tremor_axes: str  # case string: axes of JOINTS joined by '-'
    assignment: str  # random | cyclic | fixed (pipeline.sim.vector_env)
    max_deviation_deg: float  # |q| beyond this (or non-finite) ends the episode as terminated: a guard
    slow_torque_hz: float  # cutoff of the low-passed exoskeleton torque (reward drift, obs slow_torque)
    action: str  # force: cable forces (the paper's) | torque: joint torques, allocated (pipeline.sim.actions)
    allocation_iterations: int  # projected-gradient iterations of the torque action's allocation
    axis_balance: float  # γ: the allocation weighs tremor axis i's squared residual by (τ_ref/τ_max,i)^(2γ)
    residual: str  # none | classical | predictive | baseline: the controller the action is added to
    residual_scale: float  # ρ: the policy's action a adds ρ·a to the baseline's action a_base ∈ [−1, 1]
    residual_tremor_ref: float  # N·m; > 0: ρ is per this much tremor, scaled by the case's peak tremor torque
    observation: ObservationConfig
    reward: RewardConfig

    def __post_init__(self) -> None:
        if self.assignment not in ASSIGNMENTS:
            raise ValueError(f"env.assignment must be one of {ASSIGNMENTS}, got {self.assignment!r}")
        axis_mask(self.tremor_axes)
        if self.slow_torque_hz <= 0:
            raise ValueError("env.slow_torque_hz must be > 0")
        if self.action not in ACTIONS:
            raise ValueError(f"env.action must be one of {ACTIONS}, got {self.action!r}")
        if self.allocation_iterations < 1:
            raise ValueError("env.allocation_iterations must be >= 1")
        if not 0 <= self.axis_balance <= 1:
            raise ValueError(f"env.axis_balance must be in [0, 1], got {self.axis_balance}")
        if self.residual not in RESIDUAL_BASES:
            raise ValueError(f"env.residual must be one of {RESIDUAL_BASES}, got {self.residual!r}")
        need = OBSERVATION_NEEDED.get(self.residual)
        if need and self.observation.mode != need:
            raise ValueError(f"env.residual={self.residual} needs observation.mode={need}, got {self.observation.mode!r}")
        if self.residual != "none" and self.action != "force":
            raise ValueError(f"env.residual={self.residual} needs env.action=force (a residual on the baseline's forces)")
        if self.residual_scale <= 0:
            raise ValueError("env.residual_scale must be > 0")
        if self.residual_tremor_ref < 0:
            raise ValueError("env.residual_tremor_ref must be >= 0 (0: residual_scale is a fraction of the cable range)")

    @property
    def residual_base(self) -> str:
        """The baseline the action is a residual on: ``none``, ``classical`` or ``predictive``."""
        return BASELINE_OF_MODE[self.observation.mode] if self.residual == "baseline" else self.residual


@dataclass
class SimParts:
    """The typed ``sim`` section: the environment's ``env`` and H4's physics (``pipeline.sim.physics``)."""

    env: EnvConfig
    physics: PhysicsConfig


def sim_section(parts: SimParts) -> dict[str, Any]:
    """``parts`` as the ``sim`` section of params.yaml (its keys in params.yaml's order)."""
    physics = dataclasses.asdict(parts.physics)
    return {"exo": physics.pop("exo"), "env": dataclasses.asdict(parts.env), **physics}


def sim_with(changes: Any = None) -> SimParts:
    """The environment's configuration as a library user gives it: ``SimParts`` as it is; a mapping,
    all or part of the ``sim`` section, written over the section as ``conf/`` ships it (``{"env":
    {"observation": {"mode": "sensor"}}}``); None: as shipped. The stages type params.yaml's
    complete section with ``sim_parts`` instead, so that a missing key there is an error."""
    if isinstance(changes, SimParts):
        return changes
    return sim_parts(overlay(shipped("sim"), changes), CONF_DIR)


def sim_parts(sim_cfg: Any, source: str | Path = PARAMS_FILE) -> SimParts:
    """Typed parts from the ``sim`` section: a dict (params.yaml's complete ``sim``) or ``SimParts``.
    The section as ``conf/`` ships it is ``sim_with()``.

    Missing and unknown keys, wrong types and impossible values raise ConfigError naming ``source``.
    """
    if isinstance(sim_cfg, SimParts):
        return sim_cfg
    sim = dict(sim_cfg)
    env = sim.get("env")
    try:
        env = env if isinstance(env, EnvConfig) else typed(EnvConfig, env, source, "sim.env")
        physics = physics_config({k: v for k, v in sim.items() if k != "env"}, source)
    except ValueError as exc:
        raise ConfigError(source, f"invalid configuration sim: {exc}") from None
    return SimParts(env, physics)
