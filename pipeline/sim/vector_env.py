"""The batched arm–tremor–exoskeleton environment: N episodes stepped as arrays, and its public contract.

Factory (used by training and evaluation)::

    make_vector_env(references, sim_cfg, num_envs, ranges="train", seed=0, case=None,
                    assignment=None, autoreset_mode="SameStep", render_mode=None) -> TremorExoVectorEnv

``references``: a list of ``Reference`` (``pipeline.sim.references.load_references``), or paths;
``sim_cfg``: ``SimParts`` (``pipeline.sim.env_config``), or a mapping written over the ``sim``
section as conf/ ships it (``sim_with``: all of params.yaml's section, or only what changes; None:
as shipped); ``ranges``: ``"train" | "test"`` randomisation ranges (docs/model.md
§4); ``seed``: the seed of every episode's randomisation; ``case``: tremor axes, e.g.
``"SAA-EFE"`` (default ``sim.env.tremor_axes``); ``assignment``: how recordings are given to envs —
``"random"`` (each episode draws one, from its episode rng: training), ``"cyclic"`` (env i's e-th
episode plays recording (i + e·N) mod R: evaluation, every recording equally often) or ``"fixed"``
(env i always plays recording i mod R); default ``sim.env.assignment``.

A step reads top to bottom in ``_advance``, each part in its own module: the action map turns the
policy's action into the cable command (``pipeline.sim.actions``: force, torque allocation,
residual), the plant steps the arm and its twin without the exoskeleton (``pipeline.sim.plant``,
with the equations), the reward is computed from that step (``pipeline.sim.reward``), and the
observation mode writes the next observation (``pipeline.sim.observe``, layouts in
``pipeline.sim.observation``). ``step`` adds gymnasium's autoreset (``autoreset_mode``,
``pipeline.sim.autoreset``: ``SAME_STEP`` by default, ``NEXT_STEP``, ``DISABLED``). An episode
ends ``truncated`` at its recording's end; ``terminated`` only if the deviation diverges.

Apart from the autoreset's own keys (``final_obs``, ``_final_obs``), the info entries describe
the step just taken (so the last step of an ended episode is fully reported):

| key | shape | meaning |
| --- | --- | --- |
| tremor_torque | [N, 7] N·m | tremor torque applied over this step |
| exo_torque | [N, 7] N·m | exoskeleton torque applied over this step |
| deviation, deviation_free | [N, 7] rad | q after the step, with the exoskeleton / the twin without |
| q_ref | [N, 7] rad | reference pose after the step |
| forces | [N, 7] N | delivered forces of this step |
| hand_pos, hand_pos_free | [N, 3] m | hand centre of mass after the step, torso frame |
| tremor_mask | [N, 7] bool | tremor axes |
| group, reference_index, step, episode_index | [N] int | movement group, recording, step index k, episode counter |
| reward_terms | {term: [N]} | unweighted terms of the reward's form: suppression, drift, unwanted, force, smooth (``relative``) or axis, smooth, torque, force, unwanted, drift (``paper``; ``pipeline.sim.reward``) |

Every step returns new arrays (some are views of that step's own arrays) that later steps never
modify, as gymnasium asks. ``reset`` returns the obs and q_ref, reference_index, group,
tremor_mask, episode_index (0-based, as in step infos).

Seeding: every episode's randomisation (recording choice, anatomy, actuator precision and shifts,
tremor, sensor noise) comes from ``np.random.default_rng([seed, env index, episode counter])``,
which never sees an action: the same seed (with the same ``num_envs`` and ``assignment``) gives
every controller the same recordings, parameters and tremor realisations (paired evaluation).

Public, non-privileged attributes controllers may read: ``num_envs``, ``dt`` (s), ``f_max`` [n] N,
``n_cables``, ``tremor_mask`` [7] bool, ``case``, ``episode_step`` [N], ``exo`` (the nominal cable
geometry), ``nominal_anatomy`` (I, D, K), ``compliance`` (K⁻¹ of it), ``slow_alpha`` (the slow torque's
low-pass factor α), ``max_tremor_torque`` [7] N·m, ``axis_weights`` (the allocations' weights of the
tremor axes, ``sim.env.axis_balance``; None: all 1), ``residual_authority`` (the residual's ρ of this
case), ``torque_actions`` (``action: torque``), ``obs_buffer`` (``view(obs, block)``),
``observation_layout()``, ``config`` (EnvConfig), ``device_pose()`` (the pose the device knows).
``forces(actions)`` maps actions to commanded forces in N; ``force_actions`` (torque actions) and
``residual_actions`` (a residual: its baseline's state advances) give the cable command.

``privileged()`` hands a controller what it may not observe (the oracle uses it): the tremor
torque of the step about to be taken, the torque matrix at the current pose with the true shifts,
the precision, the true deviation.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pipeline.arm import N_JOINTS
from pipeline.sim.actions import make_action_map, residual_authority
from pipeline.sim.allocation import actions_to_forces, tremor_axis_weights
from pipeline.sim.autoreset import make_autoreset
from pipeline.sim.env_config import ASSIGNMENTS, EnvConfig, SimParts, sim_with
from pipeline.sim.exo import CableExo
from pipeline.sim.observation import ObservationBuffer
from pipeline.sim.observe import make_observation_mode
from pipeline.sim.plant import Plant, PlantStep
from pipeline.sim.randomisation import RANGE_SETS, patient_ranges, sample_episode_params
from pipeline.sim.references import Reference, load_references
from pipeline.sim.reward import EnvReward
from pipeline.sim.tremor import TremorGenerator, axis_mask, load_patient_tremor, resolve_case
from pipeline.sim.wrist_rate import place_wrist_tremor


class _Step(NamedTuple):
    """One step of N envs (``TremorExoVectorEnv._advance``): fresh arrays that later steps never modify."""

    obs: np.ndarray  # [N, dim] float32
    reward: np.ndarray  # [N]
    terms: np.ndarray  # [N, n_terms] unweighted reward terms, ``reward_fn.terms`` order
    physics: PlantStep  # torques, states of the arm and the twin, forces, kinematics, step, ends


class TremorExoVectorEnv(VectorEnv):
    """N arm–tremor–exoskeleton episodes stepped as arrays (module docstring).

    ``autoreset_mode``: an ``AutoresetMode`` or its value (module docstring); ``DISABLED`` (used
    by the single env) leaves ended episodes for ``reset(options={"reset_mask": ...})`` / ``reset_envs``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(self, references: Sequence[Reference], num_envs: int, parts: SimParts, ranges: str = "train",
                 seed: int = 0, case: str | None = None, assignment: str | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP, render_mode: str | None = None):
        if not references:
            raise ValueError("no reference recordings")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        phys, cfg = parts.physics, parts.env
        bad = [r.name for r in references if not np.isclose(r.dt, phys.dt)]
        if bad:
            raise ValueError(f"references {bad[:3]} have a step of {references[0].dt} s, the simulation sim.dt={phys.dt} s")
        if ranges not in RANGE_SETS:
            raise ValueError(f"ranges must be one of {list(RANGE_SETS)}, got {ranges!r}")
        self.config: EnvConfig = cfg
        self.parts, self.references, self.ranges_name = parts, list(references), ranges
        n = self.num_envs = int(num_envs)
        self.dt, self.seed_value = float(phys.dt), int(seed)
        self.patient = load_patient_tremor(phys.tremor)  # None unless sim.tremor uses a patient's tremor
        on_patient = self.patient is not None and phys.tremor.source_for(ranges) == "patient"
        self.case = resolve_case(case or cfg.tremor_axes, self.patient, cfg.tremor_axes)
        self.tremor_mask = axis_mask(self.case)
        if on_patient and self.patient.wrist is not None:  # a wrist patient: its torque placed on the case's axes
            self.patient = place_wrist_tremor(self.patient, self.tremor_mask, phys.anatomy.matrices(),
                                              np.concatenate([r.q_ref for r in self.references]), self.dt)
        self.ranges = getattr(phys.randomisation, ranges)
        if on_patient:
            spread = phys.tremor.patient_train if ranges == "train" else phys.tremor.patient_test
            self.ranges = patient_ranges(self.ranges, self.patient, spread)
        self.assignment = assignment or cfg.assignment
        if self.assignment not in ASSIGNMENTS:
            raise ValueError(f"assignment must be one of {ASSIGNMENTS}, got {self.assignment!r}")
        self.autoreset = make_autoreset(autoreset_mode, n)
        self.autoreset_mode = self.autoreset.mode
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = render_mode

        self.exo = CableExo(phys.exo, hand_length=phys.body.hand_length)
        self.f_max, self.n_cables = self.exo.f_max, self.exo.n_cables
        self.nominal_anatomy = phys.anatomy.matrices()
        self.tremor = (TremorGenerator(phys.tremor, self.patient.axis_scale(np.asarray(phys.tremor.max_torque)), self.patient.normalise)
                       if on_patient else TremorGenerator(phys.tremor))
        self.max_tremor_torque = self.tremor.max_torque
        peak_torque = self.tremor.max_torque * self.tremor.axis_scale  # N·m per joint, the patient's scale included (a wrist patient's: its fundamental)
        self.axis_weights = tremor_axis_weights(peak_torque, self.tremor_mask, cfg.axis_balance)
        self.residual_authority = residual_authority(cfg, peak_torque, self.tremor_mask)
        self.max_deviation = np.deg2rad(cfg.max_deviation_deg)
        self.plant = Plant(self.references, n, self.dt, self.exo, self.tremor, self.tremor_mask, self.nominal_anatomy,
                           cfg.slow_torque_hz, self.max_deviation)
        self.dynamics, self.slow_alpha, self.compliance = self.plant.dynamics, self.plant.slow_alpha, self.plant.compliance
        self.reward_fn = EnvReward(cfg.reward, self.exo, self.max_tremor_torque, self.tremor_mask, n, self.slow_alpha,
                                   self.plant)
        self.obs_buffer = ObservationBuffer(cfg.observation, n, self.exo.names)
        self.obs_mode = make_observation_mode(self.obs_buffer, self.plant, self.exo, self.max_tremor_torque,
                                              self.nominal_anatomy)
        self._ref_group = np.array([r.group for r in self.references])
        self._episode = np.zeros(n, dtype=np.int64)
        self._episode_info: dict[str, np.ndarray] = {}  # per-episode info entries (reset_envs)
        self._renderer = None
        self.torque_actions = cfg.action == "torque"
        self.actions = make_action_map(cfg, self)  # last: a shadow baseline reads the attributes above
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_buffer.dim,), np.float32)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (self.actions.size,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)

    # ------------------------------------------------------------------------------------ resets
    def _episode_rng(self, i: int) -> np.random.Generator:
        return np.random.default_rng([self.seed_value, int(i), int(self._episode[i])])

    def _choose_reference(self, i: int, rng: np.random.Generator) -> int:
        r, e = len(self.references), int(self._episode[i])
        if self.assignment == "random":
            return int(rng.integers(r))
        if self.assignment == "cyclic":
            return (i + e * self.num_envs) % r
        return i % r

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset every env, or those of ``options["reset_mask"]`` ([N] bool, gymnasium's convention);
        a ``seed`` restarts the episode counters (same seed → same episodes)."""
        mask = (options or {}).get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},), got {mask!r}")
        if seed is not None:
            self.seed_value = int(seed)
            self._episode[:] = 0
        ids = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        self.reset_envs(ids)
        self.autoreset.reset(ids)
        return self.obs_buffer.data.copy(), self._reset_info()

    def reset_envs(self, ids: np.ndarray) -> None:
        """Start a new episode in envs ``ids`` (their episode counters advance after); every draw
        of an episode comes from its own rng, in this order: recording, parameters, tremor, noise."""
        ids = np.asarray(ids, dtype=np.int64)
        if ids.size == 0:
            return
        rngs = [self._episode_rng(i) for i in ids]
        refs = [self._choose_reference(int(i), rng) for i, rng in zip(ids, rngs)]
        params = [sample_episode_params(rng, self.ranges, self.n_cables, self.nominal_anatomy) for rng in rngs]
        geo = self.plant.reset(ids, refs, params, rngs)
        self.reward_fn.reset(ids)
        self.obs_mode.reset(ids, geo, rngs)
        self._episode[ids] += 1
        self._episode_info = {  # the info entries that change only at a reset (episode_info hands out copies)
            "tremor_mask": np.broadcast_to(self.tremor_mask, (self.num_envs, N_JOINTS)).copy(),
            "group": self._ref_group[self.plant.ref],
            "reference_index": self.plant.ref.copy(),
            "episode_index": self._episode - 1,  # 0 for the first episode after reset(seed)
        }

    def episode_info(self) -> dict[str, np.ndarray]:
        """Fresh copies of the per-episode info entries (every call returns new data, as gymnasium asks)."""
        return {key: value.copy() for key, value in self._episode_info.items()}

    def _reset_info(self) -> dict[str, Any]:
        return {"q_ref": self.plant.q_ref[self.plant.start + self.plant.k], **self.episode_info()}

    # -------------------------------------------------------------------------------------- step
    def step(self, actions: np.ndarray):
        return self.autoreset.step(self, actions)

    def advance(self, actions: np.ndarray):
        """One step of every env without autoreset: (obs, reward, terminated, truncated, info)."""
        s = self._advance(actions)
        p = s.physics
        return s.obs, s.reward, p.terminated, p.truncated, self._step_info(s)

    def _advance(self, actions: np.ndarray) -> _Step:
        """The step of every env (module docstring), as fresh arrays that later steps never modify."""
        p = self.plant.step(self.actions.command(actions, self))
        reward, terms = self.reward_fn.step(p)
        return _Step(self.obs_mode.write(p), reward, terms, p)

    def _step_info(self, s: _Step) -> dict[str, Any]:
        """The batched info of a step (module docstring table): new arrays, never modified later."""
        p, n = s.physics, self.num_envs
        return {
            "tremor_torque": p.tremor_torque,
            "exo_torque": p.exo_torque,
            "deviation": p.state[:, 0, :N_JOINTS],
            "deviation_free": p.state[:, 1, :N_JOINTS],
            "q_ref": p.q_ref,
            "forces": p.forces,
            "hand_pos": p.joints[:n, 3],
            "hand_pos_free": p.joints[n:, 3],
            **self.episode_info(),
            "step": p.step,
            "reward_terms": dict(zip(self.reward_fn.terms, s.terms.T)),
        }

    # ---------------------------------------------------------------------------------- actions
    def forces(self, actions: np.ndarray) -> np.ndarray:
        """Commanded forces [N, n] N from actions in [−1, 1] (clipped; torque actions allocated; with a
        residual the command is ``residual_actions(a)``, which this does not apply)."""
        if self.torque_actions:
            actions = self.force_actions(actions)
        return actions_to_forces(actions, self.f_max)

    def force_actions(self, torque_actions: np.ndarray) -> np.ndarray:
        """Cable-force actions [N, n] ∈ [−1, 1] for joint-torque actions [N, 7] (``action: torque``,
        ``pipeline.sim.actions.JointTorques``)."""
        return self.actions.command(torque_actions, self)

    def residual_actions(self, actions: np.ndarray) -> np.ndarray:
        """The command a_base + ρ·a (``sim.env.residual``) for the policy's actions [N, n]: the
        baseline acts on the current observation (its state advances: call once per step)."""
        return self.actions.command(actions, self)

    def device_pose(self) -> np.ndarray:
        """[N, 7] rad: the pose the device knows at the current step — the true pose in paper mode
        (its joint positions are observed), the measured angles of the five measured joints in
        sensor mode (the wrist at 0)."""
        return self.obs_mode.device_pose()

    # ------------------------------------------------------------------------------ controllers
    @property
    def episode_step(self) -> np.ndarray:
        """[N] steps taken in each env's current episode (0 right after a reset)."""
        return self.plant.k.copy()

    def privileged(self) -> dict[str, np.ndarray]:
        """What no observation holds, for privileged controllers (the oracle) and diagnostics."""
        return self.plant.privileged()

    def observation_layout(self) -> list[str]:
        return self.obs_buffer.layout()

    # ---------------------------------------------------------------------------------- render
    def render(self):
        """(RGB frame [H, W, 3] uint8 of env 0,) from pybullet's software renderer."""
        from pipeline.sim.bullet import BulletRenderer  # pybullet: only where frames are wanted

        if self._renderer is None:
            self._renderer = BulletRenderer(self.parts.physics)
        return (self._renderer.render(self.plant.pose()[0], self.plant.forces[0], self.plant.shifts[0]),)

    def close_extras(self, **kwargs) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_vector_env(
    references: Sequence[Reference] | Sequence[str | Path] | str | Path,
    sim_cfg: Any = None,
    num_envs: int | None = None,
    ranges: str = "train",
    seed: int = 0,
    case: str | None = None,
    assignment: str | None = None,
    **kwargs: Any,
) -> TremorExoVectorEnv:
    """The batched environment (module docstring). ``num_envs`` defaults to one per recording;
    ``kwargs``: ``autoreset_mode``, ``render_mode`` of ``TremorExoVectorEnv``."""
    if isinstance(references, (str, Path)) or (references and not isinstance(references[0], Reference)):
        references = load_references(references)  # type: ignore[arg-type]
    refs = list(references)  # type: ignore[arg-type]
    return TremorExoVectorEnv(refs, num_envs or len(refs), sim_with(sim_cfg), ranges, seed, case, assignment, **kwargs)
