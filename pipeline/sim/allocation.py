"""Bounded least-squares allocation of joint torques to pull-only cables.

The oracle and the classical controller allocate the torque they want against the tremor with it,
and the environment's ``torque`` action mode allocates the policy's joint torques with it
(``pipeline.sim.actions``): forces F ∈ [0, F_max] that produce a target torque on the tremor axes
while keeping the torque on the other joints and the effort small.
"""

from __future__ import annotations

import functools

import numpy as np

from pipeline.arm import N_JOINTS


def actions_to_forces(actions: np.ndarray, f_max: np.ndarray) -> np.ndarray:
    """Forces [N, n] N that the commands ``actions`` ∈ [−1, 1] ask for (clipped): (a + 1)/2 · F_max."""
    u = (np.asarray(actions, dtype=float) + 1.0) * 0.5
    return np.minimum(np.maximum(u, 0.0, out=u), 1.0, out=u) * f_max


def forces_to_actions(forces: np.ndarray, f_max: np.ndarray) -> np.ndarray:
    """Actions ∈ [−1, 1] that command ``forces`` [N, n] N."""
    return np.clip(2.0 * forces / f_max - 1.0, -1.0, 1.0).astype(np.float32)


def tremor_axis_weights(max_torque: np.ndarray, mask: np.ndarray, balance: float) -> np.ndarray | None:
    """Weights w_i = (τ_ref/τ_max,i)^(2·balance) of each tremor axis' squared residual: τ_max [7] N·m the
    axes' tremor torque scale, τ_ref the largest over the tremor axes ``mask`` [7] bool. At balance 1
    each axis' residual counts relative to its own tremor, at 0 in N·m (None: all weights 1). With one
    tremor axis the weight is 1 whatever the balance."""
    if balance == 0:
        return None
    ref = np.max(np.where(mask, max_torque, 0.0))
    return (ref / np.asarray(max_torque, dtype=float)) ** (2.0 * balance)


def allocate_forces(
    matrix: np.ndarray,
    target: np.ndarray,
    mask: np.ndarray,
    f_max: np.ndarray,
    off_axis_weight: float = 0.3,
    effort_weight: float = 1e-4,
    iterations: int = 100,
    extra: tuple[np.ndarray, np.ndarray] | None = None,
    axis_weights: np.ndarray | None = None,
) -> np.ndarray:
    """Forces F [N, n] in [0, F_max] minimising Σ_A w_i (M·F − target)_i² + λ Σ_U (M·F)² + μ Σ (F/F_max)²
    (+ ‖E·F − e‖² with ``extra`` = (E [N, r, n], e [N, r]), further least-squares rows).

    ``axis_weights`` w [7] or [N, 7] weighs each tremor axis' squared residual (default 1;
    ``tremor_axis_weights``).

    ``matrix`` M [N, 7, n] N·m/N (precision folded in), ``target`` [N, 7] N·m (only its tremor axes
    count), ``mask`` [N, 7] or [7] bool tremor axes. Batched FISTA (accelerated projected gradient)
    on the Jacobi-scaled v = u·√diag(H), u = F/F_max ∈ [0, 1]ⁿ.
    """
    n = matrix.shape[0]
    m = np.broadcast_to(mask, (n, N_JOINTS))
    w = np.where(m, 1.0 if axis_weights is None else axis_weights, off_axis_weight)  # [N, 7]
    a = matrix * f_max  # [N, 7, n]: torque per unit u
    aw = a * w[:, :, None]
    h = np.swapaxes(a, 1, 2) @ aw + effort_weight * np.eye(a.shape[2])  # [N, n, n]
    g = (np.swapaxes(aw, 1, 2) @ (target * m)[:, :, None])[:, :, 0]
    if extra is not None:
        e_mat = extra[0] * f_max  # [N, r, n] per unit u
        h = h + np.swapaxes(e_mat, 1, 2) @ e_mat
        g = g + (np.swapaxes(e_mat, 1, 2) @ extra[1][:, :, None])[:, :, 0]
    d = 1.0 / np.sqrt(np.einsum("nii->ni", h))  # Jacobi scaling: u = d·v
    h = h * d[:, :, None] * d[:, None, :]
    g = g * d
    upper = 1.0 / d
    step = 1.0 / np.linalg.eigvalsh(h)[:, -1:]  # [N, 1]
    v = y = np.zeros_like(g)
    for momentum in _fista_momenta(iterations):
        v_new = np.minimum(np.maximum(y - step * ((h @ y[:, :, None])[:, :, 0] - g), 0.0), upper)
        y = v_new + momentum * (v_new - v)
        v = v_new
    return v * d * f_max


@functools.cache
def _fista_momenta(iterations: int) -> tuple[float, ...]:
    """FISTA's momentum coefficients (t_k − 1)/t_{k+1}, t_1 = 1, t_{k+1} = (1 + √(1 + 4 t_k²))/2."""
    momenta, t = [], 1.0
    for _ in range(iterations):
        t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        momenta.append((t - 1.0) / t_new)
        t = t_new
    return tuple(momenta)
