"""The reward: each case measured against its own tremor (ours, the default), or the paper's form.

``sim.env.reward.form`` chooses:

- ``relative`` (``RelativeReward``, the default): the quantities the evaluation scores
  (docs/metrics.md), per step, each against the free twin of the same episode: the same arm, the
  same tremor, no exoskeleton. With A the case's tremor axes (n_A = |A| ≥ 1) and U the others,

  | term | per step | why |
  | --- | --- | --- |
  | suppression | mean_A max(1 − y_i²/σ_i², −c) | y: the arm's deviation band-passed to the tremor band (causal 2nd-order Butterworth, ``band_hz``), rad; σ_i²: the mean square of the same filter's output on the free twin over the whole episode. The episode mean of 1 − y²/σ² is the tremor-band power removed on axis i, as the evaluation's ``power_reduction_pct`` (a causal filter in place of Welch's spectrum), with the coupling of the arm's joints included: a torque that cancels on one axis and shakes another through the coupled inertia is not paid for. c (``suppression_clip``) bounds a step's amplification (y² ≥ (1 + c)σ²) |
  | drift | −Σ_j (v_j/d_0)² | v: the arm's deviation low-passed (first order, ``sim.env.slow_torque_hz``), the slow departure from the voluntary path that the evaluation's ``voluntary_deviation_deg`` measures below 2 Hz; d_0 = ``drift_scale_deg`` |
  | unwanted | −Σ_U τ_x,j² / mean_A σ_τ,i² | exoskeleton torque on the axes without tremor, against the case's mean-square tremor torque σ_τ² (off by default: its effect on the tremor axes is in the suppression term, its slow effect in the drift term) |
  | force | −mean_k F_k/F_max,k | effort |
  | smooth | −mean_k ((F_k − 2F_k⁻¹ + F_k⁻²)/(2 F_max,k))² | the force's second difference (jerk at fixed dt) |

  Zero force earns 0 on every term but drift (the free arm's own slow deviation), over any episode:
  the suppression term's episode mean is then exactly 0. Every case and every axis is measured in
  units of its own tremor, so one set of weights serves the 15 cases (``make bench-reward`` audits
  it: oracle > classical > none on every case). The reward uses what no device observes (the arm's
  true deviation, the twin): it is the simulator's judgement, not the controller's input.

- ``paper`` (``pipeline.sim.reward_paper``): the paper's five terms (eq. 12–17), repaired, and an
  optional drift term; ``experiment=paper`` uses it with the paper's weights.

``EnvReward`` wires either form into the environment's step (``pipeline.sim.plant.PlantStep``): it
keeps the force history of the smoothness term and v, and, at a reset, measures the free twin's
tremor over the new episodes (``Plant.free_deviation``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import butter, sosfilt

from pipeline.arm import N_JOINTS
from pipeline.sim.kinematics import FOREARM_BODIES
from pipeline.sim.reward_paper import TERMS as PAPER_TERMS
from pipeline.sim.reward_paper import PaperReward, PaperRewardConfig

if TYPE_CHECKING:
    from pipeline.sim.exo import CableExo
    from pipeline.sim.plant import Plant, PlantStep

FORMS = ("relative", "paper")
DRIFTS = ("torque", "deviation")
RELATIVE_TERMS: tuple[str, ...] = ("suppression", "drift", "unwanted", "force", "smooth")


@dataclass
class RelativeRewardConfig:
    """Weights and scales of the ``relative`` form (module table)."""

    w_suppression: float
    suppression_clip: float  # c: a step's suppression on an axis is at least −c
    band_hz: list[float]  # the tremor band of y (Hz)
    w_drift: float
    drift_scale_deg: float  # d_0, deg: Σ_j (v_j/d_0)² costs w_drift
    w_unwanted: float
    w_force: float
    w_smooth: float

    def __post_init__(self) -> None:
        if self.suppression_clip <= 0 or self.drift_scale_deg <= 0:
            raise ValueError("reward.relative.suppression_clip and drift_scale_deg must be > 0")
        if len(self.band_hz) != 2 or not 0 < self.band_hz[0] < self.band_hz[1]:
            raise ValueError(f"reward.relative.band_hz must be [low, high] Hz with 0 < low < high, got {self.band_hz}")


@dataclass
class RewardConfig:
    """``sim.env.reward``: the form and each form's settings."""

    form: str  # relative (ours) | paper (eq. 12–17, repaired)
    relative: RelativeRewardConfig
    paper: PaperRewardConfig
    drift: str  # the paper form's drift d: torque (K⁻¹·s) | deviation (v, the low-passed deviation)

    def __post_init__(self) -> None:
        if self.form not in FORMS:
            raise ValueError(f"reward.form must be one of {FORMS}, got {self.form!r}")
        if self.drift not in DRIFTS:
            raise ValueError(f"reward.drift must be one of {DRIFTS}, got {self.drift!r}")

    @property
    def terms(self) -> tuple[str, ...]:
        """The names of the unweighted terms, in the order of ``EnvReward.step``'s columns."""
        return RELATIVE_TERMS if self.form == "relative" else PAPER_TERMS


class RelativeReward:
    """The ``relative`` form for N envs (module table); its state is each env's band-pass filter
    and its episode's scales."""

    def __init__(self, config: RelativeRewardConfig, n: int, dt: float, f_max: np.ndarray, tremor_mask: np.ndarray):
        self.config = config
        self.sos = butter(2, list(config.band_hz), btype="bandpass", fs=1.0 / dt, output="sos")  # [2, 6]
        self.state = np.zeros((len(self.sos), 2, n, N_JOINTS))  # direct form II transposed, per section
        self.sigma2 = np.ones((n, N_JOINTS))  # rad², the free twin's band-passed mean square
        self.torque2 = np.ones(n)  # N·m², the case's mean-square tremor torque
        self.mask = np.asarray(tremor_mask, dtype=float)
        self.axis_weight = self.mask / max(self.mask.sum(), 1.0)
        self.inv_f_max = 1.0 / np.asarray(f_max, dtype=float)
        self.inv_d0_2 = 1.0 / np.deg2rad(config.drift_scale_deg) ** 2
        self.weights = np.array([getattr(config, f"w_{t}") for t in RELATIVE_TERMS])

    def reset(self, ids: np.ndarray, free_deviation: np.ndarray, tremor: np.ndarray, steps: np.ndarray) -> None:
        """Scales of new episodes in envs ``ids``: the twin's deviation [n, T, 7] rad and the tremor
        torque [n, T, 7] N·m over their ``steps`` [n] steps."""
        self.state[:, :, ids] = 0.0
        y = sosfilt(self.sos, free_deviation, axis=1)
        on = self.mask.astype(bool)
        for j, i in enumerate(ids):
            t = int(steps[j])
            self.sigma2[i] = np.maximum((y[j, :t] ** 2).mean(axis=0), 1e-18)
            self.torque2[i] = max(float((tremor[j, :t, on] ** 2).mean()), 1e-12)

    def _band(self, x: np.ndarray) -> np.ndarray:
        """One sample of the causal band-pass for every env (advances its state)."""
        for s, (b0, b1, b2, _, a1, a2) in enumerate(self.sos):
            z0, z1 = self.state[s]
            y = b0 * x + z0
            self.state[s, 0] = b1 * x - a1 * y + z1
            self.state[s, 1] = b2 * x - a2 * y
            x = y
        return x

    def compute(self, deviation: np.ndarray, slow: np.ndarray, exo_torque: np.ndarray, forces: np.ndarray,
                forces_prev: np.ndarray, forces_prev2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r [N], terms [N, 5] in ``RELATIVE_TERMS`` order) of one step: the arm's deviation and its
        low-passed value v [N, 7] rad after it, the exoskeleton torque [N, 7] N·m, forces [N, n] N."""
        y = self._band(deviation)
        per_axis = np.maximum(1.0 - y * y / self.sigma2, -self.config.suppression_clip)
        jerk = (forces - 2.0 * forces_prev + forces_prev2) * (0.5 * self.inv_f_max)
        terms = np.stack([
            per_axis @ self.axis_weight,
            -(slow * slow).sum(axis=1) * self.inv_d0_2,
            -((exo_torque * exo_torque) @ (1.0 - self.mask)) / self.torque2,
            -(forces * self.inv_f_max).mean(axis=1),
            -(jerk * jerk).mean(axis=1),
        ], axis=1)
        return terms @ self.weights, terms


class EnvReward:
    """The reward of the environment's step for N envs (module docstring).

    ``step(p) -> (r [N], terms [N, len(config.terms)])``; ``reset(ids)`` at the start of those envs'
    episodes (no force before the first step, v = 0), after the plant's reset.
    """

    def __init__(self, config: RewardConfig, exo: CableExo, max_tremor_torque: np.ndarray, tremor_mask: np.ndarray,
                 n: int, slow_alpha: float, plant: Plant):
        self.config, self.plant = config, plant
        self.terms = config.terms
        self.tremor_mask = tremor_mask  # the same array every step: PaperReward caches its weights
        self.forces_prev = np.zeros((n, exo.n_cables))  # delivered forces of the last two steps, N
        self.forces_prev2 = np.zeros((n, exo.n_cables))
        self.slow_alpha = slow_alpha
        relative = config.form == "relative"
        self.slow_deviation = np.zeros((n, N_JOINTS)) if relative or config.drift == "deviation" else None  # v, rad
        self._x = np.zeros((n, N_JOINTS))
        if relative:
            self.relative = RelativeReward(config.relative, n, plant.dt, exo.f_max, tremor_mask)
            self.paper = None
        else:
            on_forearm = np.isin(exo.attachment_body, FOREARM_BODIES)
            elbow, shoulder = exo.f_max[on_forearm], exo.f_max[~on_forearm]
            self.paper = PaperReward(config.paper, exo.f_max, max_tremor_torque,
                                     float(elbow.max()) if elbow.size else 0.0,
                                     float(shoulder.max()) if shoulder.size else 0.0)
            self.relative = None

    def reset(self, ids: np.ndarray) -> None:
        # the last step's info["forces"] is forces_prev: not in place
        self.forces_prev, self.forces_prev2 = self.forces_prev.copy(), self.forces_prev2.copy()
        self.forces_prev[ids] = 0.0
        self.forces_prev2[ids] = 0.0
        if self.slow_deviation is not None:
            self.slow_deviation[ids] = 0.0
        if self.relative is not None:
            plant = self.plant
            self.relative.reset(ids, plant.free_deviation(ids), plant.tremor_seq[ids], plant.last[ids])

    def step(self, p: PlantStep) -> tuple[np.ndarray, np.ndarray]:
        x = p.state[:, 0, :N_JOINTS]
        v = self.slow_deviation
        if v is not None:  # v ← α·v + (1 − α)·q
            np.add(np.multiply(v, self.slow_alpha, out=v), np.multiply(x, 1.0 - self.slow_alpha, out=self._x), out=v)
        if self.relative is not None:
            reward, terms = self.relative.compute(x, v, p.exo_torque, p.forces, self.forces_prev, self.forces_prev2)
        else:
            drift = v if self.config.drift == "deviation" else p.state[:, 0, 21:]  # v, or d = K⁻¹·s (rad)
            reward, terms = self.paper.compute(p.tremor_torque, p.exo_torque, self.tremor_mask, p.forces,
                                               self.forces_prev, self.forces_prev2, drift)
        self.forces_prev2, self.forces_prev = self.forces_prev, p.forces
        return reward, terms
