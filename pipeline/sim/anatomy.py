"""Linear coupled arm dynamics ``I·q̈ + D·q̇ + K·q = τ`` (Davidson & Charles 2017; docs/model.md §1).

Joint order ``pipeline.arm.JOINTS`` = [SFE, SAA, SEIR, EFE, FPS, WFE, WRUD]. ``q`` is the small
deviation (rad) that torque ``τ`` (N·m) causes around the voluntary trajectory; I in kg·m²,
D in N·m·s/rad, K in N·m/rad. The state of one environment is ``x = [q, q̇]`` (rad, rad/s), shape
[14]; batches are [N, 14].

``JointDynamics`` steps N environments at once with the exact zero-order-hold discretisation
(τ constant over a step of ``dt`` s)::

    x[k+1] = Ad · x[k] + Bd · τ[k],    [[Ad, Bd], [0, 1]] = expm([[A, B], [0, 0]] · dt)
    A = [[0, 1], [-I⁻¹K, -I⁻¹D]],      B = [[0], [I⁻¹]]

so the response is exact for piecewise-constant torque at any ``dt`` (no integrator error). The
discretisation is recomputed per environment whenever randomisation changes I, D, K
(``JointDynamics.set``, on reset); ``step`` is one batched matrix product.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm


N_DOF = 7
STATE_DIM = 2 * N_DOF


def symmetric_scale(rng: np.random.Generator, scale_range: tuple[float, float], n: int) -> np.ndarray:
    """[n, 7, 7] symmetric element-wise factors, each uniform in ``scale_range``."""
    lo, hi = scale_range
    u = rng.uniform(lo, hi, size=(n, N_DOF, N_DOF))
    upper = np.triu(u)
    return upper + np.swapaxes(np.triu(u, 1), 1, 2)


def sample_anatomy(
    rng: np.random.Generator,
    scale_range: tuple[float, float],
    n: int,
    nominal: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n randomised (I, D, K), each [n, 7, 7]: every element × its own symmetric factor in ``scale_range``."""
    return tuple(m * symmetric_scale(rng, scale_range, n) for m in nominal)  # type: ignore[return-value]


def continuous_system(I: np.ndarray, D: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A [..., 14, 14], B [..., 14, 7]) of ẋ = A·x + B·τ for matrices [..., 7, 7]."""
    I, D, K = np.broadcast_arrays(*(np.asarray(m, dtype=float) for m in (I, D, K)))
    batch = I.shape[:-2]
    i_inv = np.linalg.inv(I)
    a = np.zeros(batch + (STATE_DIM, STATE_DIM))
    a[..., :N_DOF, N_DOF:] = np.eye(N_DOF)
    a[..., N_DOF:, :N_DOF] = -i_inv @ K
    a[..., N_DOF:, N_DOF:] = -i_inv @ D
    b = np.zeros(batch + (STATE_DIM, N_DOF))
    b[..., N_DOF:, :] = i_inv
    return a, b


def zoh_discretise(I: np.ndarray, D: np.ndarray, K: np.ndarray, dt: float) -> np.ndarray:
    """[..., 14, 21] = [Ad | Bd]: the exact zero-order-hold step of ``dt`` s for matrices [..., 7, 7]."""
    a, b = continuous_system(I, D, K)
    batch = a.shape[:-2]
    aug = np.zeros(batch + (STATE_DIM + N_DOF, STATE_DIM + N_DOF))
    aug[..., :STATE_DIM, :STATE_DIM] = a
    aug[..., :STATE_DIM, STATE_DIM:] = b
    flat = aug.reshape((-1,) + aug.shape[-2:]) * dt
    phi = np.stack([expm(m) for m in flat]).reshape(aug.shape)
    return np.ascontiguousarray(phi[..., :STATE_DIM, :])


def modal_frequencies_hz(I: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The 7 modal frequencies |λ|/2π (Hz, ascending) of the damped system, one per conjugate pair."""
    a, _ = continuous_system(I, D, K)
    lam = np.linalg.eigvals(a)
    return np.sort(np.abs(lam))[::2] / (2 * np.pi)


def frequency_response(I: np.ndarray, D: np.ndarray, K: np.ndarray, freq_hz: float) -> np.ndarray:
    """Complex receptance H [7, 7] (rad per N·m): q = H·τ for τ = Re(τ̂·e^{jωt}) in steady state."""
    w = 2 * np.pi * freq_hz
    return np.linalg.inv(K - w**2 * I + 1j * w * D)


class JointDynamics:
    """Exact ZOH stepping of N environments' deviation state x = [q (rad), q̇ (rad/s)], [N, 14].

    ``JointDynamics(dt, I, D, K)`` takes nominal [7, 7] or per-env [N, 7, 7] matrices (``n`` sets
    the batch when they are [7, 7]). ``set(env_ids, I, D, K)`` re-discretises those envs (reset).
    """

    def __init__(self, dt: float, I: np.ndarray, D: np.ndarray, K: np.ndarray, n: int | None = None):
        self.dt = float(dt)
        phi = zoh_discretise(I, D, K, self.dt)
        if phi.ndim == 2:
            phi = np.broadcast_to(phi, (n or 1,) + phi.shape)
        elif n is not None and phi.shape[0] != n:
            raise ValueError(f"got {phi.shape[0]} anatomy sets for n={n} environments")
        self.phi = np.array(phi)  # [N, 14, 21]: [Ad | Bd], an owned writable copy
        self._z = np.zeros((self.n, STATE_DIM + N_DOF, 1))

    @property
    def n(self) -> int:
        return self.phi.shape[0]

    @property
    def ad(self) -> np.ndarray:
        """[N, 14, 14] state transition over one step."""
        return self.phi[:, :, :STATE_DIM]

    @property
    def bd(self) -> np.ndarray:
        """[N, 14, 7] input matrix of one step (per N·m held over the step)."""
        return self.phi[:, :, STATE_DIM:]

    def set(self, env_ids: np.ndarray | list[int] | int, I: np.ndarray, D: np.ndarray, K: np.ndarray) -> None:
        """Re-discretise environments ``env_ids`` for new matrices ([7, 7] or [len(env_ids), 7, 7])."""
        ids = np.atleast_1d(np.asarray(env_ids, dtype=int))
        phi = zoh_discretise(I, D, K, self.dt)
        self.phi[ids] = phi

    def step(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Next state [N, 14] from state x [N, 14] and torque τ [N, 7] (N·m) held over ``dt``."""
        z = self._z
        z[:, :STATE_DIM, 0] = x
        z[:, STATE_DIM:, 0] = tau
        return np.matmul(self.phi, z)[:, :, 0]
