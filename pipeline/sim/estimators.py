"""What a worn device can estimate from its own sensors: the tremor torque that acted over the last step.

``TremorTorqueObserver`` is a disturbance observer (Ohnishi et al. 1996; used for tremor by Taheri
et al. 2013) on the *nominal* anatomy, for N environments. At decision time t it takes the IMU
angles θ and rates ω of the five measured joints (rad, rad/s) at t and t − 1 and the force F(t−1)
the load cells measured over the last step (N), and returns the torque that acted over that step
about the measured joints (N·m)::

    τ̂ = I·(ω_t − ω_{t−1})/dt + D·(ω_t + ω_{t−1})/2 + K·(θ_t + θ_{t−1})/2 + wrist load − M̂(θ_{t−1})·F(t−1)

M̂ is the nominal cable geometry at the measured pose (the wrist at 0). The wrist is not measured:
a nominal model of it, driven by the measured arm motion, simulates its load on the arm joints
(the wrist is inertially coupled to SEIR and EFE). A causal 2nd-order Butterworth high-pass
(``highpass_hz``) then removes the slow voluntary part (the reference motion's own torque), which
leaves the tremor torque, with a phase lead of ≈ 10–20° at 4–8 Hz. The randomised anatomy of an
episode differs from the nominal one by up to ±12.5 %, which the estimate does not know.

The classical controller (``pipeline.sim.baselines``) predicts from it, and the ``sensor``
observation can hold its history (``observation.tremor_estimate``): the same estimate, one
implementation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.signal import butter, sosfilt_zi

from pipeline.arm import MEASURED_JOINTS, N_JOINTS

_N_MEAS = len(MEASURED_JOINTS)


class TremorTorqueObserver:
    """The disturbance observer and its high-pass for N envs (module docstring)."""

    def __init__(self, n: int, dt: float, nominal_anatomy: tuple[np.ndarray, np.ndarray, np.ndarray], exo: Any,
                 highpass_hz: float = 1.0, wrist_observer: bool = True):
        self.n, self.dt, self.exo, self.wrist_observer = n, float(dt), exo, wrist_observer
        i, d, k = nominal_anatomy
        self.arm = tuple(m[:_N_MEAS, :_N_MEAS] for m in nominal_anatomy)  # I, D, K of the measured joints
        self._sos = butter(2, highpass_hz, btype="highpass", fs=1.0 / dt, output="sos")[0]
        self._zi = sosfilt_zi(self._sos[None])[0]
        a, w = slice(0, _N_MEAS), slice(_N_MEAS, N_JOINTS)
        nw = N_JOINTS - _N_MEAS
        i_inv = np.linalg.inv(i[w, w])
        aug = np.zeros((3 * nw, 3 * nw))  # ZOH of the wrist model, driven by a torque
        aug[:nw, nw : 2 * nw] = np.eye(nw)
        aug[nw : 2 * nw, :nw] = -i_inv @ k[w, w]
        aug[nw : 2 * nw, nw : 2 * nw] = -i_inv @ d[w, w]
        aug[nw : 2 * nw, 2 * nw :] = i_inv
        phi = expm(aug * dt)
        self._wrist_ad, self._wrist_bd = phi[: 2 * nw, : 2 * nw], phi[: 2 * nw, 2 * nw :]
        self._coupling_wa = (i[w, a], d[w, a], k[w, a])  # how arm motion drives the wrist
        self._coupling_aw = (i[a, w], d[a, w], k[a, w])  # how wrist motion loads the arm joints
        self._z = np.zeros((n, _N_MEAS, 2))  # high-pass state (direct form II transposed)
        self._xw = np.zeros((n, 2 * nw))  # wrist model state [q_w, q̇_w]
        self.torque_matrix = np.zeros((n, N_JOINTS, exo.n_cables))  # M̂ at the newest measured pose

    def clear(self, ids: np.ndarray) -> None:
        """Forget envs ``ids``'s state (a new episode)."""
        self._z[ids] = 0.0
        self._xw[ids] = 0.0

    def _highpass(self, x: np.ndarray, first: np.ndarray) -> np.ndarray:
        b0, b1, b2, _, a1, a2 = self._sos
        z = self._z
        z[first] = self._zi * x[first][..., None]  # start in steady state: no step transient
        y = b0 * x + z[..., 0]
        z[..., 0] = b1 * x - a1 * y + z[..., 1]
        z[..., 1] = b2 * x - a2 * y
        return y

    def update(self, angle: np.ndarray, rate: np.ndarray, angle_prev: np.ndarray, rate_prev: np.ndarray,
               force_prev: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(τ̂, its high-passed value), both [N, 5] N·m, over the step before decision step ``step``
        [N] (valid where step ≥ 1), from the measured angles/rates at t and t − 1 [N, 5] and F(t−1)
        [N, n]. Also leaves M̂ at the pose of t in ``torque_matrix``."""
        n, dt = angle.shape[0], self.dt
        i_n, d_n, k_n = self.arm
        acc = (rate - rate_prev) / dt  # mean arm acceleration over the last step, rad/s²
        vel = 0.5 * (rate + rate_prev)
        pos = 0.5 * (angle + angle_prev)
        wrist_load = 0.0
        if self.wrist_observer:  # the wrist is not measured: simulate it from the arm's motion
            (iw, dw, kw), (ia, da, ka) = self._coupling_wa, self._coupling_aw
            nw = N_JOINTS - _N_MEAS
            prev = self._xw
            u = -(acc @ iw.T + vel @ dw.T + pos @ kw.T)
            nxt = prev @ self._wrist_ad.T + u @ self._wrist_bd.T
            nxt[step < 1] = 0.0
            self._xw = nxt
            wrist_load = ((nxt[:, nw:] - prev[:, nw:]) / dt @ ia.T + 0.5 * (nxt[:, nw:] + prev[:, nw:]) @ da.T
                          + 0.5 * (nxt[:, :nw] + prev[:, :nw]) @ ka.T)
        q_both = np.zeros((2 * n, N_JOINTS))
        q_both[:n, :_N_MEAS], q_both[n:, :_N_MEAS] = angle_prev, angle
        m_both = self.exo.torque_matrix(q_both)  # nominal geometry at the measured poses t−1, t
        self.torque_matrix = m_both[n:]
        tau_hat = (acc @ i_n.T + vel @ d_n.T + pos @ k_n.T + wrist_load
                   - (m_both[:n] @ force_prev[:, :, None])[:, :_N_MEAS, 0])
        return tau_hat, self._highpass(tau_hat, step == 1)
