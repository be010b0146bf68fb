"""The paper's reward form: its five terms and weights (Endrei et al. 2025 §2.2.3, eq. 12–17), repaired, and a drift term.

``r = 0.5·r_axis + 0.9·r_torque + 0.05·r_force + 0.05·r_smooth + 0.5·r_unwanted (+ w_drift·r_drift)``, batched over N
environments. Inputs per step: tremor torque τ_t and exoskeleton torque τ_x [N, 7] (N·m, joint
order ``pipeline.arm.JOINTS``), the tremor-axis mask [N, 7], the delivered forces F of this step
and the two before [N, 7] (N), the actuator limits F_max [7] (N), and the estimated slow deviation
d [N, 7] (rad, r_drift). The residual on an axis is
τ_r = τ_t + τ_x. With ``A`` the tremor axes (n_A = |A| ≥ 1) and ``U`` the others:

| term | here | paper | why we depart |
| --- | --- | --- | --- |
| r_axis | (1/n_A)·#{i∈A : abs(τ_r,i) < abs(τ_t,i)} ∈ [0, 1] | eq. 13: w_a·n_a, n_a = number of axes *with tremor* | the paper's term is a constant: it pays for nothing. Ours counts axes whose torque is actually reduced; zero force earns 0 |
| r_torque | (exp(−ρ) − e⁻¹)/(1 − e⁻¹), ρ = mean_A (abs(τ_r,i) + ε_i)/(abs(τ_t,i) + ε_i) | eq. 14: exp(−ρ) with ε = 0 | eq. 14 pays e⁻¹ ≈ 0.37 for zero force and divides by zero where the tremor crosses 0. Ours: exactly 0 for zero force, → 1 for full cancellation of a large tremor, < 0 (≥ −0.58) for making it worse (also torque added where the tremor is near 0); ε_i = ``torque_eps``·max tremor torque_i |
| r_force | exp(−ΣF/(F_e + F_s)) − 1 ∈ (−1, 0] | eq. 15: exp(−ΣF/(F_e+F_s)) | shifted by −1 so that zero force is 0, not a pay-out; same gradient |
| r_smooth | −mean_i ((F_i − 2F_i⁻¹ + F_i⁻²)/(2·F_max,i))² ∈ [−1, 0] | eq. 16: +(1/(N·(F_e+F_s)/2))·Σ(jerk)², added with + | eq. 16 *rewards* jerk (a positive sum added to the reward) and mixes N² with N. Ours penalises the normalised second difference of the force (jerk at fixed dt): smoother is better, 0 is the best |
| r_unwanted | exp(−Σ_U abs(τ_x,i)/s_u) − 1 ∈ (−1, 0] | eq. 17: exp(−Σ_U r_i/((F_e+F_s)/2)) | eq. 17 divides N·m by N and pays 1 for doing nothing; ours uses a torque scale s_u = ``unwanted_scale`` N·m and is 0 for no interference |
| r_drift | exp(−Σ_j (d_j/d_0)²) − 1 ∈ (−1, 0], d = K⁻¹·s | none | the paper's terms pay only per-step cancellation; cables pull only, so cancelling a large tremor saturates asymmetrically and leaves a slow (DC) torque that drags the arm off its voluntary path (EFE K ≈ 8.7 N·m/rad, FPS K ≈ 0.76). s is the exoskeleton torque low-passed by the environment (first order, ``slow_torque_hz``, observed as the ``slow_torque`` block, so the term is Markov in the observation), K the nominal stiffness, d the static deviation s would hold (rad); d_0 = ``drift_scale_deg``. 0 without force |

r_drift is ours (weight 0 in ``experiment=paper``). F_e, F_s: the elbow and shoulder actuator limits (the largest of each), as in the paper. Every term
is 0 when the exoskeleton does nothing, so a zero-force policy earns a return of exactly 0 and
anything above 0 is suppression paid for by effort, jerk and interference. The paper also weights
r_axis twice (w_a inside eq. 13 and in eq. 12); we weight it once. Forces before the episode's
first step are zero (the device starts relaxed).

With ``drift: deviation`` (ours) d is instead v, the arm's deviation from its voluntary path
low-passed by the same filter (``pipeline.sim.reward.EnvReward`` keeps it), the quantity the
evaluation's voluntary deviation measures: the term then pays no penalty for a cancellation that
holds the arm on its path, and zero force pays for the free arm's own slow deviation. F_e and F_s
are the limits of the cables attached on the forearm and of the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The order of ``compute``'s rows: the exp-shaped terms last and side by side (one exp for all of them).
TERMS: tuple[str, ...] = ("axis", "smooth", "torque", "force", "unwanted", "drift")
_N_ROWS = len(TERMS)
_EXP_TERMS = slice(2, _N_ROWS)
_E_INV = float(np.exp(-1.0))
_TORQUE_GAIN = 1.0 / (1.0 - _E_INV)


@dataclass
class PaperRewardConfig:
    """Weights of the six terms and the normalisers that keep each bounded.

    The shipped weights (conf/sim/env/default.yaml) depart from the paper's (``experiment=paper``:
    0.05 force, 0.5 unwanted, s_u 2.5 N·m): force 0.25, unwanted 1.0 with s_u = 0.25 N·m. Measured on the default budget
    (EFE, test ranges): the paper's weights let TD7 pull the shoulder cables for nothing (0.26 N·m
    off-axis torque, 4.5° slow SAA deviation); these cut that to the oracle's 0.016 N·m and the
    worst-joint slow deviation to ≈ 2.4° at 73–74 % tremor-band power removal (2 seeds).
    """

    w_axis: float
    w_torque: float
    w_force: float
    w_smooth: float
    w_unwanted: float
    torque_eps: float  # ε_i of r_torque as a fraction of axis i's maximum tremor torque
    unwanted_scale: float  # s_u, N·m of torque on non-tremor axes that costs 1 − e⁻¹ of w_unwanted
    w_drift: float
    drift_scale_deg: float  # d_0, deg of estimated slow deviation K⁻¹·s that costs 1 − e⁻¹ of w_drift

    def __post_init__(self) -> None:
        if self.torque_eps <= 0 or self.unwanted_scale <= 0 or self.drift_scale_deg <= 0:
            raise ValueError("reward.torque_eps, reward.unwanted_scale and reward.drift_scale_deg must be > 0")


class PaperReward:
    """Batched reward: ``reward(...) -> (r [N], {term: [N]})`` (unweighted terms; see module table).

    ``compute(...) -> (r [N], terms [N, 6])`` is the same without the dict (the environment's step).
    ``drift`` [N, 7] is the estimated slow deviation d = K⁻¹·s (rad) of each env (None: zero, the
    drift term is then 0).
    """

    def __init__(self, config: PaperRewardConfig, f_max: np.ndarray, max_tremor_torque: np.ndarray, f_elbow: float, f_shoulder: float):
        self.config = config
        self.weights = np.array([getattr(config, f"w_{t}") for t in TERMS])
        self.eps = config.torque_eps * np.asarray(max_tremor_torque, dtype=float)  # [7] N·m
        self.inv_jerk_scale = 1.0 / (2.0 * np.asarray(f_max, dtype=float))  # [7] 1/N
        self.inv_force_scale = 1.0 / (f_elbow + f_shoulder)
        self.inv_unwanted = 1.0 / config.unwanted_scale
        self.inv_drift2 = 1.0 / np.deg2rad(config.drift_scale_deg) ** 2  # 1/rad²
        self._mask = None
        self._work: _Work | None = None  # per-step work arrays, sized for the last N

    def _weights_for(self, mask: np.ndarray) -> np.ndarray:
        """[..., 6, 7] per-axis weights of the six sums in ``TERMS`` order (normalisers and signs folded in)."""
        m = mask.astype(float)
        inv_n = 1.0 / np.maximum(m.sum(axis=-1, keepdims=True), 1.0)
        w = np.empty(mask.shape[:-1] + (_N_ROWS, mask.shape[-1]))
        w[..., 0, :] = m * inv_n  # share of tremor axes reduced
        w[..., 1, :] = -(self.inv_jerk_scale**2) / mask.shape[-1]  # −mean normalised jerk²
        w[..., 2, :] = -m * inv_n  # −ρ
        w[..., 3, :] = -self.inv_force_scale  # −ΣF/(F_e + F_s)
        w[..., 4, :] = (m - 1.0) * self.inv_unwanted  # −Σ_U abs(τ_x)/s_u
        w[..., 5, :] = -self.inv_drift2  # −Σ (d/d_0)²
        return w

    def __call__(
        self,
        tau_tremor: np.ndarray,
        tau_exo: np.ndarray,
        mask: np.ndarray,
        forces: np.ndarray,
        forces_prev: np.ndarray,
        forces_prev2: np.ndarray,
        drift: np.ndarray | None = None,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Reward [N] and the unweighted terms {name: [N]} for one step of N envs (module table).

        ``mask`` [7] or [N, 7] bool tremor axes (its weights are cached while the same array is passed).
        """
        reward, terms = self.compute(tau_tremor, tau_exo, mask, forces, forces_prev, forces_prev2, drift)
        return reward, dict(zip(TERMS, terms.T))

    def compute(
        self,
        tau_tremor: np.ndarray,
        tau_exo: np.ndarray,
        mask: np.ndarray,
        forces: np.ndarray,
        forces_prev: np.ndarray,
        forces_prev2: np.ndarray,
        drift: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """As ``__call__``, with the terms as one fresh array [N, 6] (columns in ``TERMS`` order)."""
        w = self._work
        if mask is not self._mask or w is None or w.n != tau_tremor.shape[0]:
            self._mask, self._w = mask, self._weights_for(mask)
            w = self._work = _Work(tau_tremor.shape[0], self._w, self.eps)
        abs_t, abs_r, jerk, rows = w.abs_t, w.abs_r, w.jerk, w.rows
        np.abs(tau_tremor, out=abs_t)
        np.abs(np.add(tau_tremor, tau_exo, out=abs_r), out=abs_r)
        rows[0][...] = np.less(abs_r, abs_t, out=w.reduced)
        np.subtract(forces, np.multiply(forces_prev, w.two, out=jerk), out=jerk)  # F − 2F⁻¹ + F⁻²
        np.add(jerk, forces_prev2, out=jerk)
        np.multiply(jerk, jerk, out=rows[1])
        np.divide(np.add(abs_r, w.eps, out=abs_r), np.add(abs_t, w.eps, out=abs_t), out=rows[2])
        rows[3][...] = forces
        np.abs(tau_exo, out=rows[4])
        if drift is None:
            rows[5][...] = 0.0
        else:
            np.multiply(drift, drift, out=rows[5])
        if w.block is not None:  # one mask for all envs: Σ_j weight[t, j]·row_t[j] as one matrix product
            terms = w.per_axis_flat @ w.block  # [N, 6]
        else:
            terms = np.multiply(w.per_axis, w.weights, out=w.per_axis).sum(axis=2)
        bounded = terms[:, _EXP_TERMS]  # (−ρ, −ΣF/(F_e+F_s), −Σ_U abs(τ_x)/s_u, −Σ(d/d_0)²) -> the exp-shaped terms
        np.subtract(np.multiply(np.exp(bounded, out=bounded), w.gain, out=bounded), w.offset, out=bounded)
        return terms @ self.weights, terms

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_mask": None, "_work": None}  # work arrays are views: rebuilt on use


class _Work:
    """Work arrays of ``PaperReward.compute`` for N envs, and its constants at the exact operand shapes
    (numpy's per-call cost at small N is lowest without broadcasting or Python scalars)."""

    def __init__(self, n: int, weights: np.ndarray, eps: np.ndarray):
        j = weights.shape[-1]
        self.n = n
        self.per_axis = np.zeros((n, _N_ROWS, j))
        self.rows = [self.per_axis[:, t] for t in range(_N_ROWS)]
        self.per_axis_flat = self.per_axis.reshape(n, _N_ROWS * j)
        self.weights = np.broadcast_to(weights, (n, _N_ROWS, j)).copy()
        # [6·7, 6] block diagonal: column t holds weights[t] in rows 7t … 7t + 6 (a shared mask only)
        eye = np.eye(_N_ROWS)[:, None, :]
        self.block = None if weights.ndim > 2 else (weights[:, :, None] * eye).reshape(_N_ROWS * j, _N_ROWS)
        self.eps = np.broadcast_to(eps, (n, j)).copy()
        self.two = np.full((n, j), 2.0)
        # exp-shaped terms: torque (exp(−ρ) − e⁻¹)/(1 − e⁻¹), force, unwanted and drift exp(·) − 1
        self.gain = np.broadcast_to([_TORQUE_GAIN, 1.0, 1.0, 1.0], (n, 4)).copy()
        self.offset = np.broadcast_to([_TORQUE_GAIN * _E_INV, 1.0, 1.0, 1.0], (n, 4)).copy()
        self.abs_t, self.abs_r, self.jerk = np.zeros((n, j)), np.zeros((n, j)), np.zeros((n, j))
        self.reduced = np.zeros((n, j), dtype=bool)
