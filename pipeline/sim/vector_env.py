"""The batched arm–tremor–exoskeleton environment: N episodes stepped as arrays.

Factory (used by training and evaluation)::

    make_vector_env(references, sim_cfg, num_envs, ranges="train", seed=0, case=None,
                    assignment=None, autoreset_mode="SameStep", render_mode=None) -> TremorExoVectorEnv

``references``: a list of ``Reference`` (``pipeline.sim.references.load_references``), or paths;
``sim_cfg``: the ``sim`` section of ``params.yaml`` (a dict, or a typed config with ``.env``,
``.exo`` ...); ``ranges``: ``"train" | "test"`` randomisation ranges (docs/model.md §4); ``seed``:
the seed of every episode's randomisation; ``case``: tremor axes, e.g. ``"SAA-EFE"`` (default
``sim.env.tremor_axes``); ``assignment``: how recordings are given to envs — ``"random"`` (each
episode draws one, from its episode rng: training), ``"cyclic"`` (env i's e-th episode plays
recording (i + e·N) mod R: evaluation, every recording equally often) or ``"fixed"`` (env i always
plays recording i mod R); default ``sim.env.assignment``.

Physics of one step of env i at step k of its episode (recording with T samples, T − 1 steps, the
pose at step k is ``q_ref[k] + q``, joint order ``pipeline.arm.JOINTS``, rad)::

    F      = clip((a + 1)/2, 0, 1) · F_max · precision           (N, delivered; a the action ∈ [−1, 1]⁷)
    τ_exo  = M(q_ref[k] + q, shifts) · F                          (N·m; M from pipeline.sim.exo)
    τ      = τ_tremor[k] + τ_exo                                  (N·m, held over dt)
    x      ← Ad·x + Bd·τ            twin: x_free ← Ad·x_free + Bd·τ_tremor[k]
    s      ← α·s + (1 − α)·τ_exo,   α = exp(−2π·slow_torque_hz·dt)   (slow torque, 0 at reset)
    d      = K⁻¹·s                                                (rad, the drift it would hold; K nominal)
    v      ← α·v + (1 − α)·q                                      (rad, the slow deviation itself, 0 at reset)

with x = [q, q̇] carried across steps (exact ZOH, ``pipeline.sim.anatomy``). x, s and d come from one
linear map of [x; s; τ_tremor; τ_exo] (``_phi_t``), the low-pass being part of the discrete-time system. The twin is the same
episode without the exoskeleton (deviation_free, hand_pos_free in info). An episode ends
``truncated`` at its recording's end; ``terminated`` only if the deviation diverges (non-finite or
beyond ``max_deviation_deg``).

The reward's drift term (``pipeline.sim.reward``) penalises ``sim.env.drift``: ``torque`` — d, the
static deviation the low-passed exoskeleton torque would hold (what the exoskeleton's torque alone
implies, leaking a fifth of a 5 Hz cancelling torque through the 1 Hz low-pass); ``deviation``
(ours) — v, the low-passed deviation of the arm from its voluntary path, the quantity the
evaluation's voluntary deviation measures, 0 for a perfect cancellation that does not drift.
The ``slow_torque`` observation block holds d in either case: what the device computes from its own
forces (it cannot know its deviation from the voluntary path), and which answers within the step
to a constant torque.

Actions (``sim.env.action``): ``force`` (the paper's) — a ∈ [−1, 1]ⁿ, one per cable, as above;
``torque`` (ours) — a ∈ [−1, 1]⁷ are joint torques a_j·(max tremor torque_j) N·m wanted on the
tremor axes (the other components are ignored), which the device turns into cable forces by the
bounded least squares the baselines use, with its nominal geometry (``force_actions``): the policy
learns *what* torque to apply, not how seven pull-only cables on a coupled arm produce it.

Residual control (``sim.env.residual``, ours; force actions only): ``none`` — the action is the
command; ``classical`` (sensor observation) or ``predictive`` (paper observation), or ``baseline``
(whichever of the two the observation mode allows, so that one setting serves both) — a baseline
controller of ``pipeline.sim.baselines`` runs inside the environment on the observation the policy
gets, and the command is its action plus ``residual_scale`` × the policy's, a_base + ρ·a, clipped to
[−1, 1]: a zero action reproduces the baseline exactly, and the policy learns what to change
(residual policy learning, Silver et al. 2018; Johannink et al. 2019). With ``residual_tremor_ref``
τ₀ > 0 (N·m) ρ is per τ₀ of tremor: the case's ρ (``residual_authority``) is residual_scale ×
τ_case/τ₀, τ_case the largest peak tremor torque among the case's axes (the patient's scale
included), so that the policy's room around the baseline follows the tremor it corrects.

Autoreset (``autoreset_mode``, gymnasium's modes; ``metadata["autoreset_mode"]`` says which):

- ``SAME_STEP`` (default; training): where an episode ended, the returned obs is already the *new*
  episode's first observation, and ``info["final_obs"]`` [N, dim] holds the ended episode's last
  one (rows valid where ``info["_final_obs"]``; both keys present only on steps where some episode
  ended).
- ``NEXT_STEP`` (gymnasium's default, which its vector observation wrappers such as
  ``NormalizeObservation`` require): an ended env returns its last obs; on the next step it ignores
  its action and restarts: first obs, reward 0, not terminated or truncated, its info rows those of
  a reset (zero torques, forces and deviations, ``step`` −1, hand on the reference).
- ``DISABLED``: ended envs wait for ``reset(options={"reset_mask": mask})`` (or ``reset_envs``).

All other info entries describe the step just taken (so the last step of an ended episode is
fully reported):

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
| reward_terms | {axis, torque, force, smooth, unwanted, drift: [N]} | unweighted terms (``pipeline.sim.reward``) |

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
case), ``obs_buffer`` (``view(obs,
block)``), ``observation_layout()``, ``config`` (EnvConfig), ``device_pose()`` (the pose the device knows).
``forces(actions)`` maps actions to N.

``privileged()`` hands a controller what it may not observe (the oracle uses it): the tremor
torque of the step about to be taken, the torque matrix at the current pose with the true shifts,
the precision, the true deviation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from pipeline.arm import MEASURED_JOINTS, N_JOINTS, SHOULDER_CENTRE
from pipeline.config import PARAMS_FILE, typed
from pipeline.errors import ConfigError
from pipeline.sim.allocation import allocate_forces, forces_to_actions, tremor_axis_weights
from pipeline.sim.anatomy import JointDynamics
from pipeline.sim.baselines import OBSERVATION_NEEDED, make_controller
from pipeline.sim.exo import CableExo
from pipeline.sim.kinematics import FOREARM_BODIES
from pipeline.sim.observation import (
    ANGLE_SCALE,
    CABLE_SCALE,
    POSITION_SCALE,
    RATE_SCALE,
    SLOW_SCALE,
    ObservationBuffer,
    ObservationConfig,
    joint_features,
)
from pipeline.sim.physics import PhysicsConfig, physics_config
from pipeline.sim.randomisation import patient_ranges, sample_episode_params
from pipeline.sim.references import Reference, load_references
from pipeline.sim.reward import TERMS, Reward, RewardConfig
from pipeline.sim.tremor import TremorGenerator, axis_mask, load_patient_tremor, resolve_case

ASSIGNMENTS = ("random", "cyclic", "fixed")
ACTIONS = ("force", "torque")
DRIFTS = ("torque", "deviation")
RESIDUAL_BASES = ("none", *OBSERVATION_NEEDED, "baseline")  # baseline: the observation mode's own
_MODE_BASELINE = {mode: name for name, mode in OBSERVATION_NEEDED.items()}
_N_MEAS = len(MEASURED_JOINTS)


@dataclass
class EnvConfig:
    """``sim.env`` (conf/sim/env/default.yaml)."""

    tremor_axes: str = "EFE"  # case string: axes of JOINTS joined by '-'
    assignment: str = "random"  # random | cyclic | fixed (module docstring)
    max_deviation_deg: float = 360.0  # |q| beyond this (or non-finite) ends the episode as terminated: a guard
    slow_torque_hz: float = 1.0  # cutoff of the low-passed exoskeleton torque (reward drift, obs slow_torque)
    drift: str = "torque"  # the reward's drift: torque (d = K⁻¹·s) | deviation (d = v, the slow deviation; docstring)
    action: str = "force"  # force: cable forces (the paper's) | torque: joint torques, allocated (module docstring)
    allocation_iterations: int = 30  # projected-gradient iterations of the torque action's allocation
    axis_balance: float = 1.0  # γ: the allocation weighs tremor axis i's squared residual by (τ_ref/τ_max,i)^(2γ)
    residual: str = "none"  # none | classical | predictive | baseline: the controller the action is added to
    residual_scale: float = 0.5  # ρ: the policy's action a adds ρ·a to the baseline's action a_base ∈ [−1, 1]
    residual_tremor_ref: float = 0.0  # N·m; > 0: ρ is per this much tremor, scaled by the case's peak tremor torque
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        if self.assignment not in ASSIGNMENTS:
            raise ValueError(f"env.assignment must be one of {ASSIGNMENTS}, got {self.assignment!r}")
        axis_mask(self.tremor_axes)
        if self.slow_torque_hz <= 0:
            raise ValueError("env.slow_torque_hz must be > 0")
        if self.drift not in DRIFTS:
            raise ValueError(f"env.drift must be one of {DRIFTS}, got {self.drift!r}")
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
        return _MODE_BASELINE[self.observation.mode] if self.residual == "baseline" else self.residual


@dataclass
class SimParts:
    """The typed ``sim`` section: the environment's ``env`` and H4's physics (``pipeline.sim.physics``)."""

    env: EnvConfig
    physics: PhysicsConfig


def sim_parts(sim_cfg: Any = None, source: str | Path = PARAMS_FILE) -> SimParts:
    """Typed parts from the ``sim`` section: a dict (params.yaml ``sim``), ``SimParts``, or None (defaults).

    Unknown keys, wrong types and impossible values raise ConfigError naming ``source``.
    """
    if isinstance(sim_cfg, SimParts):
        return sim_cfg
    sim = dict(sim_cfg or {})
    env = sim.get("env")
    try:
        env = env if isinstance(env, EnvConfig) else typed(EnvConfig, env or {}, source, "sim.env")
        physics = physics_config({k: v for k, v in sim.items() if k != "env"}, source)
    except ValueError as exc:
        raise ConfigError(source, f"invalid configuration sim: {exc}") from None
    return SimParts(env, physics)


class _Step(NamedTuple):
    """One step of N envs (``TremorExoVectorEnv._advance``): fresh arrays that later steps never modify."""

    obs: np.ndarray  # [N, dim] float32
    reward: np.ndarray  # [N]
    terminated: np.ndarray  # [N] bool
    truncated: np.ndarray  # [N] bool
    tremor_torque: np.ndarray  # [N, 7] N·m
    exo_torque: np.ndarray  # [N, 7] N·m
    state: np.ndarray  # [N, 2, 28] (q, q̇, s, d) after the step of the arm (row 0) and the twin (row 1; s = d = 0)
    q_ref: np.ndarray  # [N, 7] rad
    forces: np.ndarray  # [N, n] N
    joints: np.ndarray  # [2N, 4, 3] m: joint points of the arms, then of the twins
    terms: np.ndarray  # [N, 6] unweighted reward terms, ``reward.TERMS`` order
    step: np.ndarray  # [N] step index k of this step


class _StepConstants:
    """The constants of ``_advance`` at the exact shapes of their operands, [N, ...] (numpy's
    per-call cost at small N is lowest without broadcasting or Python scalars)."""

    def __init__(self, n: int, f_max: np.ndarray, max_tremor: np.ndarray, cable_zero: np.ndarray, max_dev: float):
        full = lambda v, shape: np.broadcast_to(np.asarray(v, dtype=float), shape).copy()  # noqa: E731
        nc = len(f_max)
        self.minus_one, self.one = full(-1.0, (n, nc)), full(1.0, (n, nc))
        self.f_max = full(f_max, (n, nc))  # N
        self.max_tremor = full(max_tremor, (n, N_JOINTS))  # N·m
        self.cable_zero, self.cable_scale = full(cable_zero, (n, nc)), full(CABLE_SCALE, (n, nc))  # m
        self.shoulder, self.position_scale = full(SHOULDER_CENTRE, (n, 4, 3)), full(POSITION_SCALE, (n, 4, 3))  # m
        self.angle_scale, self.rate_scale = full(ANGLE_SCALE, (n, _N_MEAS)), full(RATE_SCALE, (n, _N_MEAS))
        self.slow_scale = full(SLOW_SCALE, (n, N_JOINTS))  # rad
        self.max_deviation = full(max_dev, (n,))  # rad
        self.step = np.ones(n, dtype=np.int64)


class TremorExoVectorEnv(VectorEnv):
    """N arm–tremor–exoskeleton episodes stepped as arrays (module docstring).

    ``autoreset_mode``: an ``AutoresetMode`` or its value (module docstring); ``DISABLED`` (used
    by the single env) leaves ended episodes for ``reset(options={"reset_mask": ...})`` / ``reset_envs``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(
        self,
        references: Sequence[Reference],
        num_envs: int,
        parts: SimParts,
        ranges: str = "train",
        seed: int = 0,
        case: str | None = None,
        assignment: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        render_mode: str | None = None,
    ):
        if not references:
            raise ValueError("no reference recordings")
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        phys = parts.physics
        bad = [r.name for r in references if not np.isclose(r.dt, phys.dt)]
        if bad:
            raise ValueError(f"references {bad[:3]} have a step of {references[0].dt} s, the simulation sim.dt={phys.dt} s")
        cfg = parts.env
        self.config = cfg
        self.parts = parts
        self.references = list(references)
        self.num_envs = int(num_envs)
        self.dt = float(phys.dt)
        if ranges not in ("train", "test"):
            raise ValueError(f"ranges must be 'train' or 'test', got {ranges!r}")
        self.ranges_name = ranges
        self.patient = load_patient_tremor(phys.tremor)  # None unless sim.tremor uses a patient's tremor
        on_patient = self.patient is not None and phys.tremor.source_for(ranges) == "patient"
        self.ranges = getattr(phys.randomisation, ranges)
        if on_patient:
            self.ranges = patient_ranges(self.ranges, self.patient, getattr(phys.tremor, f"patient_{ranges}"))
        self.case = resolve_case(case or cfg.tremor_axes, self.patient)
        self.tremor_mask = axis_mask(self.case)
        self.assignment = assignment or cfg.assignment
        if self.assignment not in ASSIGNMENTS:
            raise ValueError(f"assignment must be one of {ASSIGNMENTS}, got {self.assignment!r}")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self._pending = np.zeros(int(num_envs), dtype=bool)  # NEXT_STEP: envs that restart on the next step
        self.render_mode = render_mode
        self.seed_value = int(seed)

        self.exo = CableExo(phys.exo, hand_length=phys.body.hand_length)
        self.f_max = self.exo.f_max
        self.n_cables = self.exo.n_cables
        self.nominal_anatomy = phys.anatomy.matrices()
        self.tremor = TremorGenerator(phys.tremor, self.patient.axis_scale(np.asarray(phys.tremor.max_torque)) if on_patient else None)
        self.max_tremor_torque = self.tremor.max_torque
        peak_torque = self.tremor.max_torque * self.tremor.axis_scale  # N·m per joint, the patient's scale included
        self.axis_weights = tremor_axis_weights(peak_torque, self.tremor_mask, cfg.axis_balance)
        self.residual_authority = cfg.residual_scale  # ρ of this case (sim.env.residual_tremor_ref)
        if cfg.residual_tremor_ref > 0:
            self.residual_authority *= float(peak_torque[self.tremor_mask].max()) / cfg.residual_tremor_ref
        on_forearm = np.isin(self.exo.attachment_body, FOREARM_BODIES)
        elbow, shoulder = self.f_max[on_forearm], self.f_max[~on_forearm]
        self.reward_fn = Reward(
            cfg.reward,
            self.f_max,
            self.max_tremor_torque,
            float(elbow.max()) if elbow.size else 0.0,
            float(shoulder.max()) if shoulder.size else 0.0,
        )
        self.max_deviation = np.deg2rad(cfg.max_deviation_deg)

        # concatenated references: sample k of env i is row offset[i] + k
        self._ref_len = np.array([r.n_samples for r in self.references])
        self._ref_start = np.concatenate([[0], np.cumsum(self._ref_len)[:-1]])
        self._q_ref = np.concatenate([r.q_ref for r in self.references])
        self._qd_ref = np.concatenate([r.qd_ref for r in self.references])
        self._ref_group = np.array([r.group for r in self.references])
        max_len = int(self._ref_len.max())

        n, nc = self.num_envs, self.n_cables
        self.obs_buffer = ObservationBuffer(cfg.observation, n, self.exo.names)
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_buffer.dim,), np.float32)
        self.torque_actions = cfg.action == "torque"
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (N_JOINTS if self.torque_actions else nc,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._sensor = cfg.observation.mode == "sensor"
        self._cable_zero = self.exo.cable_lengths(np.zeros((1, N_JOINTS)))[0]  # m, path lengths at the zero pose
        self._exo_batch = self.exo.batch(2 * n)  # the arms [:N] and their twins [N:], same shifts

        self.dynamics = JointDynamics(self.dt, *self.nominal_anatomy, n=n)
        self.dynamics.phi = np.array(self.dynamics.phi)  # writable for n = 1 too (reset re-discretises rows)
        self._z = np.zeros((n, 2, 35))  # (x, s, τ_tremor, τ_exo) of the arm (row 0) and the twin (row 1: τ_exo 0)
        self._tremor_seq = np.zeros((n, max_len, N_JOINTS))
        self._noise = np.zeros((n, max_len, 2 * _N_MEAS))
        self._precision = np.ones((n, nc))
        self._half_force = np.broadcast_to(0.5 * self.f_max, (n, nc)).copy()  # N, F_max·precision/2
        self._shifts = np.zeros((n, nc, 3))
        self._ref = np.zeros(n, dtype=np.int64)
        self._start = np.zeros(n, dtype=np.int64)
        self._last = np.ones(n, dtype=np.int64)  # number of steps of the episode (T − 1)
        self._k = np.zeros(n, dtype=np.int64)
        self._episode = np.zeros(n, dtype=np.int64)
        self._f1 = np.zeros((n, nc))  # delivered forces of the last two steps
        self._f2 = np.zeros((n, nc))
        self._matrix = np.zeros((n, N_JOINTS, nc))  # torque matrix at the current pose
        self._q2 = np.zeros((2 * n, N_JOINTS))
        self._arange = np.arange(n)
        self._mask_b = np.broadcast_to(self.tremor_mask, (n, N_JOINTS))
        self._episode_info: dict[str, np.ndarray] = {}  # per-episode info entries (reset_envs)
        self._scratch = {"pts": np.zeros((n, 4, 3)),
                         "meas": np.zeros((n, _N_MEAS)), "row": np.zeros(n, dtype=np.int64),
                         "q": np.zeros((n, N_JOINTS))}
        self._c = _StepConstants(n, self.f_max, self.max_tremor_torque, self._cable_zero, self.max_deviation)
        # [x; s; d]_new = Φ·[x; s; τ_tremor; τ_exo]: rows 0:14 [Ad | 0 | Bd | Bd] (per episode), 14:21
        # the low-pass of τ_exo into s (N·m), 21:28 d = K⁻¹·s_new (rad, nominal K). Stored as Φᵀ
        # [N, 35, 28] for row vectors: the arm's and the twin's states are contiguous rows of z.
        self.slow_alpha = alpha = float(np.exp(-2.0 * np.pi * cfg.slow_torque_hz * self.dt))
        self.compliance = np.linalg.inv(self.nominal_anatomy[2])  # K⁻¹, rad/(N·m)
        low_pass = np.zeros((N_JOINTS, 35))
        low_pass[:, 14:21], low_pass[:, 28:35] = alpha * np.eye(N_JOINTS), (1.0 - alpha) * np.eye(N_JOINTS)
        self._phi_t = np.zeros((n, 35, 28))
        self._phi_t[:, :, 14:21] = low_pass.T
        self._phi_t[:, :, 21:28] = (self.compliance @ low_pass).T
        self._set_phi(self._arange)
        self._slow_obs = "slow_torque" in self.obs_buffer.blocks
        self._drift_deviation = cfg.drift == "deviation"
        self._slow_q = np.zeros((n, N_JOINTS))  # v: the low-passed deviation (rad)
        self._renderer = None
        self._renderer_shifts = None
        self.residual_base = None  # the baseline inside the environment (sim.env.residual)
        if cfg.residual_base != "none":
            self.residual_base = make_controller(cfg.residual_base, self)

    # ----------------------------------------------------------------------------------- seeding
    def _episode_rng(self, i: int) -> np.random.Generator:
        return np.random.default_rng([self.seed_value, int(i), int(self._episode[i])])

    def _choose_reference(self, i: int, rng: np.random.Generator) -> int:
        r, e = len(self.references), int(self._episode[i])
        if self.assignment == "random":
            return int(rng.integers(r))
        if self.assignment == "cyclic":
            return (i + e * self.num_envs) % r
        return i % r

    # ------------------------------------------------------------------------------------ resets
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
        ids = self._arange if mask is None else np.flatnonzero(mask)
        self.reset_envs(ids)
        self._pending[ids] = False
        return self.obs_buffer.data.copy(), self._reset_info()

    def _reset_info(self) -> dict[str, Any]:
        return {"q_ref": self._q_ref[self._start + self._k], **self._copy_episode_info()}

    def _update_episode_info(self) -> None:
        """The info entries that change only at a reset (``_copy_episode_info`` hands out copies)."""
        self._episode_info = {
            "tremor_mask": self._mask_b.copy(),
            "group": self._ref_group[self._ref],
            "reference_index": self._ref.copy(),
            "episode_index": self._episode - 1,  # 0 for the first episode after reset(seed)
        }

    def _copy_episode_info(self) -> dict[str, np.ndarray]:
        """Fresh copies: every call returns new info data (gymnasium's contract; its checker tests it)."""
        e = self._episode_info
        return {
            "tremor_mask": e["tremor_mask"].copy(),
            "group": e["group"].copy(),
            "reference_index": e["reference_index"].copy(),
            "episode_index": e["episode_index"].copy(),
        }

    def reset_envs(self, ids: np.ndarray) -> None:
        """Start a new episode in envs ``ids`` (their episode counters advance after)."""
        ids = np.asarray(ids, dtype=np.int64)
        if ids.size == 0:
            return
        anatomy = []
        for i in ids:
            rng = self._episode_rng(i)
            ref = self._choose_reference(int(i), rng)
            n_steps = int(self._ref_len[ref]) - 1
            ep = sample_episode_params(rng, self.ranges, self.n_cables, self.nominal_anatomy)
            self._ref[i], self._start[i], self._last[i] = ref, self._ref_start[ref], n_steps
            self._tremor_seq[i, :n_steps] = self.tremor.episode(rng, n_steps, self.dt, self.tremor_mask, ep.tremor)
            self._tremor_seq[i, n_steps:] = 0.0
            self._precision[i] = ep.precision
            self._half_force[i] = 0.5 * self.f_max * ep.precision
            self._shifts[i] = ep.shifts
            noise = rng.standard_normal((n_steps + 1, 2 * _N_MEAS))
            noise[:, :_N_MEAS] *= np.deg2rad(self.config.observation.angle_noise_deg)
            noise[:, _N_MEAS:] *= self.config.observation.rate_noise
            self._noise[i, : n_steps + 1] = noise
            anatomy.append((ep.inertia, ep.damping, ep.stiffness))
        self.dynamics.set(ids, *(np.stack([a[j] for a in anatomy]) for j in range(3)))
        self._set_phi(ids)
        self._exo_batch.set_shifts(np.concatenate([ids, ids + self.num_envs]), np.concatenate([self._shifts[ids]] * 2))
        self._z[ids] = 0.0
        self._slow_q[ids] = 0.0
        self._k[ids] = 0
        self._f1, self._f2 = self._f1.copy(), self._f2.copy()  # the last step's info["forces"] is _f1: not in place
        self._f1[ids] = 0.0
        self._f2[ids] = 0.0
        self._episode[ids] += 1
        self._update_episode_info()

        ob = self.obs_buffer
        ob.fill(ids, "force", 0.0)
        if self._slow_obs:
            ob.fill(ids, "slow_torque", 0.0)
        q_abs = self._q_ref[self._start[ids]]
        geo = self.exo.evaluate(q_abs, self._shifts[ids])
        self._matrix[ids] = geo.matrix
        if self._sensor:
            ang, rate = self._measure(ids)
            ob.fill(ids, "angle", ang)
            ob.fill(ids, "rate", rate)
            ob.fill(ids, "mask", self._mask_b[ids].astype(np.float32))
        else:
            ob.fill(ids, "tremor", 0.0)
            ob.fill(ids, "cable", (geo.lengths - self._cable_zero) / CABLE_SCALE)
            ob.fill(ids, "joint", joint_features(geo.joints))

    def _set_phi(self, ids: np.ndarray) -> None:
        """Copy the discretised anatomy [Ad | Bd] of envs ``ids`` into the columns of x of ``_phi_t``."""
        phi_t = self.dynamics.phi[ids].transpose(0, 2, 1)  # [n, 21, 14]
        self._phi_t[ids, :14, :14] = phi_t[:, :14]
        self._phi_t[ids, 21:28, :14] = self._phi_t[ids, 28:35, :14] = phi_t[:, 14:]

    # -------------------------------------------------------------------------------- geometry
    def _measure(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """IMU-like measured angles and rates [n, 5] (normalised) of envs ``ids`` at their step."""
        row = self._start[ids] + self._k[ids]
        x = self._z[ids, 0, :14]
        noise = self._noise[ids, self._k[ids]]
        ang = self._q_ref[row, :_N_MEAS] + x[:, :_N_MEAS] + noise[:, :_N_MEAS]
        rate = self._qd_ref[row, :_N_MEAS] + x[:, N_JOINTS : N_JOINTS + _N_MEAS] + noise[:, _N_MEAS:]
        return ang / ANGLE_SCALE, rate / RATE_SCALE

    # -------------------------------------------------------------------------------------- step
    def forces(self, actions: np.ndarray) -> np.ndarray:
        """Commanded forces [N, n] N from actions in [−1, 1] (clipped; torque actions allocated; with a
        residual the command is ``residual_actions(a)``, which this does not apply)."""
        if self.torque_actions:
            actions = self.force_actions(actions)
        u = (np.asarray(actions, dtype=float) + 1.0) * 0.5
        return np.minimum(np.maximum(u, 0.0, out=u), 1.0, out=u) * self.f_max

    def force_actions(self, torque_actions: np.ndarray) -> np.ndarray:
        """Cable-force actions [N, n] ∈ [−1, 1] for joint-torque actions [N, 7] ∈ [−1, 1] (``action: torque``).

        The commanded torque is τ_j = a_j · (max tremor torque of joint j) N·m on the tremor axes; the
        forces are its bounded least-squares allocation (``pipeline.sim.allocation``) with the
        *nominal* cable geometry (the shifts and actuator precision are unknown to the device) at
        the pose the device knows: the true pose in paper mode (its joint positions are observed),
        the measured angles of the five measured joints in sensor mode (the wrist at 0).
        """
        target = np.clip(np.asarray(torque_actions, dtype=float), -1.0, 1.0) * self.max_tremor_torque
        f = allocate_forces(self.exo.torque_matrix(self.device_pose()), target, self.tremor_mask, self.f_max,
                            iterations=self.config.allocation_iterations, axis_weights=self.axis_weights)
        return forces_to_actions(f, self.f_max)

    def device_pose(self) -> np.ndarray:
        """[N, 7] rad: the pose the device knows at the current step — the true pose in paper mode
        (its joint positions are observed), the measured angles of the five measured joints in
        sensor mode (the wrist at 0)."""
        q = np.zeros((self.num_envs, N_JOINTS))
        if self._sensor:
            q[:, :_N_MEAS] = self.obs_buffer.view(self.obs_buffer.data, "angle")[:, 0] * ANGLE_SCALE
        else:
            q[:] = self._q_ref[self._start + self._k] + self._z[:, 0, :N_JOINTS]
        return q

    def residual_actions(self, actions: np.ndarray) -> np.ndarray:
        """The command a_base + ρ·a (``sim.env.residual``) for the policy's actions [N, n]: the
        baseline acts on the current observation (its state advances: call once per step)."""
        base = self.residual_base.act(self.obs_buffer.data, self)
        return base + np.float32(self.residual_authority) * np.asarray(actions, dtype=np.float32)

    def step(self, actions: np.ndarray):
        mode = self.autoreset_mode
        if mode is AutoresetMode.NEXT_STEP:
            restart = np.flatnonzero(self._pending)
            self._k[restart] = 0  # their ignored step stays inside their arrays; reset_envs discards it
        obs, reward, terminated, truncated, info = self.advance(actions)
        done = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and done.any():
            info["final_obs"] = obs
            info["_final_obs"] = done
            ids = np.flatnonzero(done)
            self.reset_envs(ids)
            obs = self.obs_buffer.data.copy()
        elif mode is AutoresetMode.NEXT_STEP:
            if restart.size:
                self.reset_envs(restart)
                obs = self.obs_buffer.data.copy()
                reward[restart], terminated[restart], truncated[restart] = 0.0, False, False
                self._restart_info(info, restart)
            self._pending = terminated | truncated
        return obs, reward, terminated, truncated, info

    def _restart_info(self, info: dict[str, Any], ids: np.ndarray) -> None:
        """Rows ``ids`` of a step's info as those of a reset (NEXT_STEP autoreset; module docstring)."""
        q_ref = self._q_ref[self._start[ids]]
        for key in ("tremor_torque", "exo_torque", "deviation", "deviation_free", "forces"):
            info[key][ids] = 0.0
        for terms in info["reward_terms"].values():
            terms[ids] = 0.0
        info["q_ref"][ids] = q_ref
        info["hand_pos"][ids] = info["hand_pos_free"][ids] = self.exo.joint_positions(q_ref)[:, 3]
        info["step"][ids] = -1
        info.update(self._copy_episode_info())

    def advance(self, actions: np.ndarray):
        """One step of every env without autoreset: (obs, reward, terminated, truncated, info)."""
        step = self._advance(actions)
        return step.obs, step.reward, step.terminated, step.truncated, self._step_info(step)

    def _advance(self, actions: np.ndarray) -> _Step:
        """The step of every env (module docstring), as fresh arrays that later steps never modify.

        Written for small N as well as large: in-place ufuncs on operands of the exact shape
        (``_StepConstants``), since numpy's per-call overhead dominates at N = 1.
        """
        n, k, c, tmp = self.num_envs, self._k, self._c, self._scratch
        if self.torque_actions:
            actions = self.force_actions(actions)
        elif self.residual_base is not None:
            actions = self.residual_actions(actions)
        f = np.maximum(actions, c.minus_one)  # delivered forces (a + 1)/2 · F_max · precision, a clipped to [−1, 1]
        np.minimum(f, c.one, out=f)
        np.multiply(np.add(f, c.one, out=f), self._half_force, out=f)
        tau_exo = np.matmul(self._matrix, f[:, :, None])[:, :, 0]
        tau_t = self._tremor_seq[self._arange, k]
        z = self._z
        z[:, :, 21:28] = tau_t[:, None]  # the arm and its twin
        z[:, 0, 28:] = tau_exo
        state = np.matmul(z, self._phi_t)  # [N, 2, 28]: x, s, d of the arm (row 0) and of the twin (row 1)
        z[:, :, :21] = state[:, :, :21]
        np.add(k, c.step, out=k)

        x, x_free = state[:, 0, :N_JOINTS], state[:, 1, :N_JOINTS]
        row = np.add(self._start, k, out=tmp["row"])
        q_ref = self._q_ref.take(row, axis=0)
        q2 = self._q2  # poses of the arm [:N] and of its twin [N:], one kinematics call for both
        np.add(q_ref, x, out=q2[:n])
        np.add(q_ref, x_free, out=q2[n:])
        matrix, lengths, joints = self._exo_batch.step(q2)
        self._matrix = matrix[:n]

        slow = drift = state[:, 0, 21:]  # d = K⁻¹·s (rad)
        if self._drift_deviation:  # v ← α·v + (1 − α)·q
            v = self._slow_q
            np.add(np.multiply(v, self.slow_alpha, out=v), np.multiply(x, 1.0 - self.slow_alpha, out=tmp["q"]), out=v)
            drift = v
        reward, terms = self.reward_fn.compute(tau_t, tau_exo, self.tremor_mask, f, self._f1, self._f2, drift)
        self._f2, self._f1 = self._f1, f

        ob = self.obs_buffer
        np.divide(f, c.f_max, out=ob.slot("force"))
        if self._slow_obs:
            np.divide(slow, c.slow_scale, out=ob.slot("slow_torque"))
        if self._sensor:
            noise = self._noise[self._arange, k]
            a = np.add(q_ref[:, :_N_MEAS], x[:, :_N_MEAS], out=tmp["meas"])
            np.divide(np.add(a, noise[:, :_N_MEAS], out=a), c.angle_scale, out=ob.slot("angle"))
            v = np.add(self._qd_ref[row, :_N_MEAS], state[:, 0, N_JOINTS : N_JOINTS + _N_MEAS], out=a)
            np.divide(np.add(v, noise[:, _N_MEAS:], out=v), c.rate_scale, out=ob.slot("rate"))
        else:
            np.divide(tau_t, c.max_tremor, out=ob.slot("tremor"))
            length = lengths[:n]
            np.divide(np.subtract(length, c.cable_zero, out=length), c.cable_scale, out=ob.slot("cable"))
            p = np.subtract(joints[:n], c.shoulder, out=tmp["pts"])
            np.divide(p, c.position_scale, out=ob.slot("joint").reshape(p.shape))
        obs = ob.advance()

        alive = np.less_equal(np.abs(x).max(axis=1), c.max_deviation)  # NaN compares False: terminated
        terminated = np.logical_not(alive)
        truncated = np.logical_and(np.greater_equal(k, self._last), alive)
        return _Step(obs, reward, terminated, truncated, tau_t, tau_exo, state, q_ref, f, joints, terms,
                     np.subtract(k, c.step))

    def _step_info(self, s: _Step) -> dict[str, Any]:
        """The batched info of a step (module docstring table): new arrays, never modified later."""
        n = self.num_envs
        return {
            "tremor_torque": s.tremor_torque,
            "exo_torque": s.exo_torque,
            "deviation": s.state[:, 0, :N_JOINTS],
            "deviation_free": s.state[:, 1, :N_JOINTS],
            "q_ref": s.q_ref,
            "forces": s.forces,
            "hand_pos": s.joints[:n, 3],
            "hand_pos_free": s.joints[n:, 3],
            **self._copy_episode_info(),
            "step": s.step,
            "reward_terms": dict(zip(TERMS, s.terms.T)),
        }

    # ------------------------------------------------------------------------------ controllers
    @property
    def episode_step(self) -> np.ndarray:
        """[N] steps taken in each env's current episode (0 right after a reset)."""
        return self._k.copy()

    def privileged(self) -> dict[str, np.ndarray]:
        """What no observation holds, for privileged controllers (the oracle) and diagnostics."""
        return {
            "tremor_torque": self._tremor_seq[self._arange, self._k].copy(),  # N·m, the step about to be taken
            "torque_matrix": self._matrix.copy(),  # [N, 7, n] N·m/N at the current pose, true shifts
            "precision": self._precision.copy(),
            "deviation": self._z[:, 0, :N_JOINTS].copy(),
            "velocity": self._z[:, 0, N_JOINTS:14].copy(),
            "q_ref": self._q_ref[self._start + self._k],
        }

    def observation_layout(self) -> list[str]:
        return self.obs_buffer.layout()

    # ---------------------------------------------------------------------------------- render
    def render(self):
        """(RGB frame [H, W, 3] uint8 of env 0,) from pybullet's software renderer."""
        from pipeline.sim.bullet import ArmScene

        if self._renderer is None or not np.array_equal(self._renderer_shifts, self._shifts[0]):
            if self._renderer is not None:
                self._renderer.close()  # a new episode moved the attachments: rebuild the scene
            self._renderer = ArmScene(self.exo, self.parts.physics.body, self._shifts[0])
            self._renderer_shifts = self._shifts[0].copy()
        q_abs = self._q_ref[self._start[0] + self._k[0]] + self._z[0, 0, :N_JOINTS]
        return (self._renderer.render(q_abs, self._f1[0]),)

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
    return TremorExoVectorEnv(refs, num_envs or len(refs), sim_parts(sim_cfg), ranges, seed, case, assignment, **kwargs)
