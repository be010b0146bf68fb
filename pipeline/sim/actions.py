"""Action maps: how the policy's action becomes the cable command the actuators deliver.

Every map is a small object with one interface::

    class ActionMap(Protocol):
        size: int                                                  # the policy's action size
        def command(self, actions, env) -> np.ndarray              # [N, size] -> cable command [N, n]
        def policy_action(self, command, env) -> np.ndarray        # cable command [N, n] -> [N, size]

The command is one value per cable, a ∈ [−1, 1] (clipped by the actuators), which the plant
delivers as F = (a + 1)/2 · F_max · precision (``pipeline.sim.plant``). ``env`` is the batched
environment: a map reads its public, non-privileged attributes only, as a controller does
(``pipeline.sim.baselines``). ``policy_action`` goes the other way: the policy's action that asks for
a given cable command, e.g. a teacher's (``pipeline.train.run.make_teacher``). ``make_action_map``
picks the map of ``sim.env``:

- ``CableForces`` (``action: force``, the paper's): a ∈ [−1, 1]ⁿ, one per cable, is the command.
- ``JointTorques`` (``action: torque``, ours): a ∈ [−1, 1]⁷ are joint torques a_j·(max tremor
  torque_j) N·m wanted on the tremor axes (the other components are ignored), which the device
  turns into cable forces by the bounded least squares the baselines use
  (``pipeline.sim.allocation``), with its *nominal* geometry (the shifts and actuator precision
  are unknown to it) at the pose it knows (``env.device_pose()``): the policy learns *what* torque
  to apply, not how seven pull-only cables on a coupled arm produce it.
- ``Residual`` (``residual`` other than ``none``, ours; force actions only): a baseline runs in
  shadow inside the environment (``ShadowBaseline``) on the observation the policy gets, and the
  command is its action plus ρ × the policy's, a_base + ρ·a: a zero action reproduces the baseline
  exactly, and the policy learns what to change (residual policy learning, Silver et al. 2018;
  Johannink et al. 2019). ``classical`` needs the sensor observation, ``predictive`` the paper
  one, ``baseline`` is whichever of the two the observation mode allows. ρ = ``residual_scale``;
  with ``residual_tremor_ref`` τ₀ > 0 (N·m) ρ is per τ₀ of tremor (``residual_authority``).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from pipeline.arm import N_JOINTS
from pipeline.sim.allocation import actions_to_forces, allocate_forces, forces_to_actions
from pipeline.sim.baselines import make_controller
from pipeline.sim.env_config import EnvConfig


class ActionMap(Protocol):
    size: int

    def command(self, actions: np.ndarray, env: Any) -> np.ndarray: ...

    def policy_action(self, command: np.ndarray, env: Any) -> np.ndarray: ...


class CableForces:
    """``action: force``: the action is the cable command."""

    def __init__(self, n_cables: int):
        self.size = n_cables

    def command(self, actions: np.ndarray, env: Any) -> np.ndarray:
        return actions

    def policy_action(self, command: np.ndarray, env: Any) -> np.ndarray:
        return command


class JointTorques:
    """``action: torque``: joint torques τ_j = a_j · τ_max,j N·m on the tremor axes, allocated to the
    cables on the nominal geometry at the pose the device knows (module docstring)."""

    size = N_JOINTS

    def __init__(self, max_tremor_torque: np.ndarray, tremor_mask: np.ndarray, f_max: np.ndarray,
                 iterations: int, axis_weights: np.ndarray | None):
        self.torque_scale, self.tremor_mask, self.f_max = max_tremor_torque, tremor_mask, f_max
        self.iterations, self.axis_weights = iterations, axis_weights

    def command(self, actions: np.ndarray, env: Any) -> np.ndarray:
        target = np.clip(np.asarray(actions, dtype=float), -1.0, 1.0) * self.torque_scale
        f = allocate_forces(env.exo.torque_matrix(env.device_pose()), target, self.tremor_mask, self.f_max,
                            iterations=self.iterations, axis_weights=self.axis_weights)
        return forces_to_actions(f, self.f_max)

    def policy_action(self, command: np.ndarray, env: Any) -> np.ndarray:
        """The torque action a_j = τ_j/τ_max,j (clipped, 0 off the tremor axes) of the nominal torque
        τ = M·F that the cable command's forces F = (a + 1)/2 · F_max exert at the pose the device knows."""
        forces = actions_to_forces(command, self.f_max)
        torque = (env.exo.torque_matrix(env.device_pose()) @ forces[:, :, None])[:, :, 0]
        scale = np.where(self.tremor_mask, self.torque_scale, np.inf)
        return np.clip(torque / scale, -1.0, 1.0).astype(np.float32)


class ShadowBaseline:
    """A baseline controller (``pipeline.sim.baselines``) run inside the environment on the
    observation the policy gets. Its state advances with every ``act``: call it once per step."""

    def __init__(self, name: str, env: Any):
        self.name = name
        self.controller = make_controller(name, env)

    def act(self, env: Any) -> np.ndarray:
        """The baseline's action [N, n] ∈ [−1, 1] on the env's current observation."""
        return self.controller.act(env.obs_buffer.data, env)


class Residual:
    """``residual``: the command a_base + ρ·a of a shadow baseline's action a_base and the policy's a."""

    def __init__(self, base: ShadowBaseline, authority: float, n_cables: int):
        self.base, self.size = base, n_cables
        self.authority = np.float32(authority)

    def command(self, actions: np.ndarray, env: Any) -> np.ndarray:
        return self.base.act(env) + self.authority * np.asarray(actions, dtype=np.float32)

    def policy_action(self, command: np.ndarray, env: Any) -> np.ndarray:
        raise NotImplementedError("a residual's action depends on its shadow baseline's of the same step, "
                                  "which advances once per step: no teacher can label it")


def residual_authority(cfg: EnvConfig, peak_torque: np.ndarray, tremor_mask: np.ndarray) -> float:
    """ρ of a case: ``residual_scale``, or with ``residual_tremor_ref`` τ₀ > 0 residual_scale × τ_case/τ₀,
    τ_case the largest peak tremor torque ``peak_torque`` [7] N·m (the patient's scale included)
    among the case's axes, so that the policy's room around the baseline follows the tremor it corrects."""
    rho = cfg.residual_scale
    if cfg.residual_tremor_ref > 0:
        rho *= float(peak_torque[tremor_mask].max()) / cfg.residual_tremor_ref
    return rho


def make_action_map(cfg: EnvConfig, env: Any) -> ActionMap:
    """The map of ``cfg`` for ``env`` (built last: a shadow baseline reads the env's attributes)."""
    if cfg.action == "torque":
        return JointTorques(env.max_tremor_torque, env.tremor_mask, env.f_max, cfg.allocation_iterations,
                            env.axis_weights)
    if cfg.residual_base != "none":
        return Residual(ShadowBaseline(cfg.residual_base, env), env.residual_authority, env.n_cables)
    return CableForces(env.n_cables)
