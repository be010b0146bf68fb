"""The physics of N episodes stepped as arrays: the arm with its exoskeleton, and its twin without.

One step of env i at step k of its episode (recording with T samples, T − 1 steps, the pose at
step k is ``q_ref[k] + q``, joint order ``pipeline.arm.JOINTS``, rad)::

    F      = clip((a + 1)/2, 0, 1) · F_max · precision           (N, delivered; a the cable command ∈ [−1, 1]ⁿ)
    τ_exo  = M(q_ref[k] + q, shifts) · F                          (N·m; M from pipeline.sim.exo)
    τ      = τ_tremor[k] + τ_exo                                  (N·m, held over dt)
    x      ← Ad·x + Bd·τ            twin: x_free ← Ad·x_free + Bd·τ_tremor[k]
    s      ← α·s + (1 − α)·τ_exo,   α = exp(−2π·slow_torque_hz·dt)   (slow torque, 0 at reset)
    d      = K⁻¹·s                                                (rad, the drift it would hold; K nominal)

with x = [q, q̇] carried across steps (exact ZOH, ``pipeline.sim.anatomy``). x, s and d come from
one linear map of [x; s; τ_tremor; τ_exo] (``Plant._phi_t``), the low-pass being part of the
discrete-time system. The twin is the same episode without the exoskeleton. An episode ends
``truncated`` at its recording's end; ``terminated`` only if the deviation diverges (non-finite or
beyond ``max_deviation``). Each episode's anatomy, actuator precision, attachment shifts and tremor
come from its ``EpisodeParams`` (``pipeline.sim.randomisation``) at ``reset``.

``step`` is written for small N as well as large: in-place ufuncs on operands of the exact shape,
since numpy's per-call overhead dominates at N = 1.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pipeline.arm import N_JOINTS
from pipeline.sim.anatomy import JointDynamics
from pipeline.sim.exo import CableExo, ExoGeometry
from pipeline.sim.randomisation import EpisodeParams
from pipeline.sim.references import Reference
from pipeline.sim.tremor import TremorGenerator


class PlantStep(NamedTuple):
    """One physics step of N envs: fresh arrays that later steps never modify (``row`` excepted)."""

    tremor_torque: np.ndarray  # [N, 7] N·m applied over the step
    exo_torque: np.ndarray  # [N, 7] N·m applied over the step
    state: np.ndarray  # [N, 2, 28] (q, q̇, s, d) after the step of the arm (row 0) and the twin (row 1; s = d = 0)
    q_ref: np.ndarray  # [N, 7] rad, reference pose after the step
    forces: np.ndarray  # [N, n] N delivered over the step
    lengths: np.ndarray  # [2N, n] m: cable path lengths after the step of the arms, then of the twins
    joints: np.ndarray  # [2N, 4, 3] m: joint points of the arms, then of the twins (torso frame)
    row: np.ndarray  # [N] rows of the concatenated references after the step (a work array: this step only)
    step: np.ndarray  # [N] step index k of this step
    terminated: np.ndarray  # [N] bool, the deviation diverged
    truncated: np.ndarray  # [N] bool, the recording ended


class Plant:
    """N arm–tremor–exoskeleton episodes with their twins (module docstring).

    State read by the environment and its observation: ``k`` [N] (steps taken), ``last`` [N] (the
    episode's steps), ``start`` [N] (row of each episode's first sample in ``q_ref`` / ``qd_ref``,
    the references concatenated), ``ref`` [N] (recording index), ``matrix`` [N, 7, n] (torque
    matrix at the current pose, true shifts), ``forces`` [N, n] (delivered over the last step),
    ``shifts``, ``precision``, ``tremor_seq`` [N, T_max, 7] (each episode's tremor torque).
    """

    def __init__(self, references: Sequence[Reference], n: int, dt: float, exo: CableExo, tremor: TremorGenerator,
                 tremor_mask: np.ndarray, nominal_anatomy: tuple[np.ndarray, np.ndarray, np.ndarray],
                 slow_torque_hz: float, max_deviation: float):
        self.n, self.dt, self.exo, self.tremor, self.tremor_mask = n, dt, exo, tremor, tremor_mask
        self.ref_len = np.array([r.n_samples for r in references])
        self.ref_start = np.concatenate([[0], np.cumsum(self.ref_len)[:-1]])  # sample k of env i: row start[i] + k
        self.q_ref = np.concatenate([r.q_ref for r in references])
        self.qd_ref = np.concatenate([r.qd_ref for r in references])
        self.max_len = int(self.ref_len.max())
        nc = exo.n_cables
        self.f_max = exo.f_max
        self.dynamics = JointDynamics(dt, *nominal_anatomy, n=n)
        self.dynamics.phi = np.array(self.dynamics.phi)  # writable for n = 1 too (reset re-discretises rows)
        self._z = np.zeros((n, 2, 35))  # (x, s, τ_tremor, τ_exo) of the arm (row 0) and the twin (row 1: τ_exo 0)
        self.tremor_seq = np.zeros((n, self.max_len, N_JOINTS))
        self.precision = np.ones((n, nc))
        self._half_force = np.broadcast_to(0.5 * self.f_max, (n, nc)).copy()  # N, F_max·precision/2
        self.shifts = np.zeros((n, nc, 3))
        self.ref = np.zeros(n, dtype=np.int64)
        self.start = np.zeros(n, dtype=np.int64)
        self.last = np.ones(n, dtype=np.int64)  # number of steps of the episode (T − 1)
        self.k = np.zeros(n, dtype=np.int64)
        self.forces = np.zeros((n, nc))
        self.matrix = np.zeros((n, N_JOINTS, nc))
        self._exo_batch = exo.batch(2 * n)  # the arms [:N] and their twins [N:], same shifts
        self._q2 = np.zeros((2 * n, N_JOINTS))  # poses of the arms and the twins, one kinematics call for both
        self._row = np.zeros(n, dtype=np.int64)
        self._arange = np.arange(n)
        # constants at the exact shapes of their operands (numpy's per-call cost at small N)
        self._minus_one, self._one = np.full((n, nc), -1.0), np.full((n, nc), 1.0)
        self._max_deviation = np.full(n, float(max_deviation))  # rad
        self._one_step = np.ones(n, dtype=np.int64)
        # [x; s; d]_new = Φ·[x; s; τ_tremor; τ_exo]: rows 0:14 [Ad | 0 | Bd | Bd] (per episode), 14:21
        # the low-pass of τ_exo into s (N·m), 21:28 d = K⁻¹·s_new (rad, nominal K). Stored as Φᵀ
        # [N, 35, 28] for row vectors: the arm's and the twin's states are contiguous rows of z.
        self.slow_alpha = alpha = float(np.exp(-2.0 * np.pi * slow_torque_hz * dt))
        self.compliance = np.linalg.inv(nominal_anatomy[2])  # K⁻¹, rad/(N·m)
        low_pass = np.zeros((N_JOINTS, 35))
        low_pass[:, 14:21], low_pass[:, 28:35] = alpha * np.eye(N_JOINTS), (1.0 - alpha) * np.eye(N_JOINTS)
        self._phi_t = np.zeros((n, 35, 28))
        self._phi_t[:, :, 14:21] = low_pass.T
        self._phi_t[:, :, 21:28] = (self.compliance @ low_pass).T
        self._set_phi(self._arange)

    def episode_steps(self, ref: int) -> int:
        """Steps of an episode on recording ``ref`` (its samples − 1)."""
        return int(self.ref_len[ref]) - 1

    def reset(self, ids: np.ndarray, refs: Sequence[int], params: Sequence[EpisodeParams],
              rngs: Sequence[np.random.Generator]) -> ExoGeometry:
        """Start episodes in envs ``ids`` on recordings ``refs`` with ``params``, each tremor drawn from
        its episode's rng; the exoskeleton geometry at their first poses (true shifts)."""
        for i, ref, ep, rng in zip(ids, refs, params, rngs):
            n_steps = self.episode_steps(ref)
            self.ref[i], self.start[i], self.last[i] = ref, self.ref_start[ref], n_steps
            self.tremor_seq[i, :n_steps] = self.tremor.episode(rng, n_steps, self.dt, self.tremor_mask, ep.tremor)
            self.tremor_seq[i, n_steps:] = 0.0
            self.precision[i] = ep.precision
            self._half_force[i] = 0.5 * self.f_max * ep.precision
            self.shifts[i] = ep.shifts
        self.dynamics.set(ids, *(np.stack([getattr(ep, m) for ep in params]) for m in ("inertia", "damping", "stiffness")))
        self._set_phi(ids)
        self._exo_batch.set_shifts(np.concatenate([ids, ids + self.n]), np.concatenate([self.shifts[ids]] * 2))
        self._z[ids] = 0.0
        self.k[ids] = 0
        self.forces = self.forces.copy()  # the last step's info["forces"] is this array: not in place
        self.forces[ids] = 0.0
        geo = self.exo.evaluate(self.q_ref[self.start[ids]], self.shifts[ids])
        self.matrix[ids] = geo.matrix
        return geo

    def rewind(self, ids: np.ndarray) -> None:
        """Put envs ``ids`` back to their first step, so that a step they take stays inside their
        arrays (a step that a reset discards: gymnasium's NEXT_STEP autoreset)."""
        self.k[ids] = 0

    def _set_phi(self, ids: np.ndarray) -> None:
        """Copy the discretised anatomy [Ad | Bd] of envs ``ids`` into the columns of x of ``_phi_t``."""
        phi_t = self.dynamics.phi[ids].transpose(0, 2, 1)  # [n, 21, 14]
        self._phi_t[ids, :14, :14] = phi_t[:, :14]
        self._phi_t[ids, 21:28, :14] = self._phi_t[ids, 28:35, :14] = phi_t[:, 14:]

    def step(self, command: np.ndarray) -> PlantStep:
        """Deliver the cable command [N, n] (clipped to [−1, 1]) and advance every env one step."""
        n, k = self.n, self.k
        f = np.maximum(command, self._minus_one)  # delivered forces (a + 1)/2 · F_max · precision
        np.minimum(f, self._one, out=f)
        np.multiply(np.add(f, self._one, out=f), self._half_force, out=f)
        tau_exo = np.matmul(self.matrix, f[:, :, None])[:, :, 0]
        tau_t = self.tremor_seq[self._arange, k]
        z = self._z
        z[:, :, 21:28] = tau_t[:, None]  # the arm and its twin
        z[:, 0, 28:] = tau_exo
        state = np.matmul(z, self._phi_t)  # [N, 2, 28]: x, s, d of the arm (row 0) and of the twin (row 1)
        z[:, :, :21] = state[:, :, :21]
        np.add(k, self._one_step, out=k)
        self.forces = f

        x = state[:, 0, :N_JOINTS]
        row = np.add(self.start, k, out=self._row)
        q_ref = self.q_ref.take(row, axis=0)
        q2 = self._q2
        np.add(q_ref, x, out=q2[:n])
        np.add(q_ref, state[:, 1, :N_JOINTS], out=q2[n:])
        matrix, lengths, joints = self._exo_batch.step(q2)
        self.matrix = matrix[:n]

        alive = np.less_equal(np.abs(x).max(axis=1), self._max_deviation)  # NaN compares False: terminated
        terminated = np.logical_not(alive)
        truncated = np.logical_and(np.greater_equal(k, self.last), alive)
        return PlantStep(tau_t, tau_exo, state, q_ref, f, lengths, joints, row, np.subtract(k, self._one_step),
                         terminated, truncated)

    def free_deviation(self, ids: np.ndarray) -> np.ndarray:
        """[len(ids), T_max, 7] rad: the twin's deviation after each step of the current episodes of
        envs ``ids`` (zero force; the rows past an episode's ``last`` steps are not meaningful). The
        twin does not depend on the actions, so its whole episode is known at the reset."""
        phi = self.dynamics.phi[ids]
        ad_t, bd_t = phi[:, :, :14].transpose(0, 2, 1), phi[:, :, 14:].transpose(0, 2, 1)  # row-vector form
        tremor = self.tremor_seq[ids]
        x = np.zeros((len(ids), 1, 14))
        out = np.empty((len(ids), self.max_len, N_JOINTS))
        for t in range(self.max_len):
            x = np.matmul(x, ad_t) + np.matmul(tremor[:, t : t + 1], bd_t)
            out[:, t] = x[:, 0, :N_JOINTS]
        return out

    def arm_state(self, ids: np.ndarray) -> np.ndarray:
        """[len(ids), 14] (q rad, q̇ rad/s): the arm's deviation state of envs ``ids`` at the current step."""
        return self._z[ids, 0, :14]

    def pose(self) -> np.ndarray:
        """[N, 7] rad: the true pose q_ref + q at the current step."""
        return self.q_ref[self.start + self.k] + self._z[:, 0, :N_JOINTS]

    def privileged(self) -> dict[str, np.ndarray]:
        """What no observation holds, for privileged controllers (the oracle) and diagnostics."""
        return {
            "tremor_torque": self.tremor_seq[self._arange, self.k].copy(),  # N·m, the step about to be taken
            "torque_matrix": self.matrix.copy(),  # [N, 7, n] N·m/N at the current pose, true shifts
            "precision": self.precision.copy(),
            "deviation": self._z[:, 0, :N_JOINTS].copy(),
            "velocity": self._z[:, 0, N_JOINTS:14].copy(),
            "q_ref": self.q_ref[self.start + self.k],
        }
