"""Baseline controllers with the interface of a policy; they make every learned result comparable.

A controller drives the batched environment (``pipeline.sim.vector_env.TremorExoVectorEnv``)::

    class Controller(Protocol):
        def reset(self, num_envs: int, seed: int | None = None) -> None   # before a run
        def act(self, obs: np.ndarray, env) -> np.ndarray                 # [N, dim] → actions [N, 7] ∈ [−1, 1]

``act`` is called once per step with the observation the env returned; it may read the env's
public, non-privileged attributes (``f_max``, ``dt``, ``tremor_mask``, ``episode_step``, ``exo``
geometry, ``nominal_anatomy``, ``obs_buffer`` for the layout). Only the oracle calls
``env.privileged()``. Episodes restart under a controller (autoreset): stateful controllers clear
their state for the envs whose ``episode_step`` is 0.

- ``none``      zero force.
- ``oracle``    privileged upper bound: knows the tremor torque τ_t of the step about to be taken,
  the true torque matrix M at the pose and the actuator precision p, and chooses
  F ∈ [0, F_max] minimising ``Σ_A (M·pF + τ_t)_i² + λ·Σ_U (M·pF)_i² + μ·Σ_k (F_k/F_max,k)²``
  (A tremor axes, U the others): a bounded least-squares allocation, solved for the whole batch by
  accelerated projected gradient (FISTA; agrees with ``scipy.optimize.lsq_linear``, test).
- ``classical`` sensor-only controller built from the tremor-suppression literature, using only
  the ``sensor`` observation (IMU joint angles θ and rates ω, the load cells' forces, the mask):
  (1) a disturbance observer with the *nominal* anatomy (the randomised one is unknown to it) turns
  the last two measurements into the torque that acted over the last step,
  ``τ̂ = I·(ω_t − ω_{t−1})/dt + D·(ω_t + ω_{t−1})/2 + K·(θ_t + θ_{t−1})/2 − M̂(θ_{t−1})·F_{t−1}``
  (5 measured joints; M̂ the nominal geometry at the measured pose), plus the load of the
  unmeasured wrist, which a nominal model of the wrist driven by the measured arm motion
  simulates (the wrist is inertially coupled to SEIR and EFE); (2) a causal 2nd-order
  Butterworth high-pass (1 Hz) removes the slow voluntary part of τ̂; (3) an autoregressive model
  of order 6 fitted online by recursive least squares (forgetting 0.98) predicts it one step ahead
  (two harmonics obey an AR(4) recursion exactly), which compensates the one-step actuation delay;
  (4) the oracle's bounded least squares allocates forces against the prediction, nominal geometry
  at the measured pose. Known limits: the high-pass leads the tremor phase by ≈ 10–20° at 4–8 Hz;
  the nominal anatomy differs from the episode's randomised one by up to ±12.5 %.

- ``predictive`` the classical controller's steps (3)–(4) for the ``paper`` observation, which holds
  the tremor torque of the last step itself: the RLS autoregressive model predicts the coming step's
  tremor torque from the observed ones, and the bounded least squares allocates forces against it
  with the nominal geometry at the observed pose. No disturbance observer and no high-pass are
  needed, so it shows what the paper's observation gives a model-based controller.

``OnlineAR`` is the one-step-ahead RLS predictor both use. ``make_controller(name, env, **kw)``
builds one by name.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from pipeline.arm import MEASURED_JOINTS, N_JOINTS
from pipeline.sim.allocation import allocate_forces, forces_to_actions
from pipeline.sim.estimators import TremorTorqueObserver
from pipeline.sim.observation import ANGLE_SCALE, RATE_SCALE, SLOW_SCALE

_N_MEAS = len(MEASURED_JOINTS)


class Controller(Protocol):
    def reset(self, num_envs: int, seed: int | None = None) -> None: ...

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray: ...


class NoneController:
    """Zero force."""

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        pass

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        return -np.ones((obs.shape[0], env.n_cables), dtype=np.float32)


def drift_rows(obs: np.ndarray, env: Any, m: np.ndarray, weight: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Least-squares rows (E [N, 7, n], e [N, 7]) of the slow-torque balance weight·Σ_j (d_j/1°)² for
    forces F of torque matrix ``m`` [N, 7, n] N·m/N: d = K⁻¹·s, the static deviation (rad, K nominal)
    the low-passed exoskeleton torque s holds after this step, from the observation's ``slow_torque``
    block (paper mode) — d_new = α·d_prev + (1 − α)·K⁻¹·M·F, target 0. None where weight ≤ 0."""
    if weight <= 0:
        return None
    alpha = env.slow_alpha
    d_prev = env.obs_buffer.view(obs, "slow_torque")[:, 0].astype(float) * SLOW_SCALE  # rad
    w = np.full(env.compliance.shape[0], np.sqrt(weight) / SLOW_SCALE)  # [7] per rad
    return w[:, None] * ((1.0 - alpha) * (env.compliance @ m)), -w * alpha * d_prev


class OracleController:
    """Privileged bounded least-squares cancellation of the coming step's tremor torque.

    ``drift_weight`` β > 0 adds the slow-torque balance β·Σ_j (d_j/1°)² (N·m² per deg², against the
    tremor rows' N·m²), d = K⁻¹·s the static deviation the environment's low-passed exoskeleton
    torque holds after this step (K nominal; s from the observation's ``slow_torque`` block).
    """

    def __init__(self, off_axis_weight: float = 0.3, effort_weight: float = 1e-4, iterations: int = 100,
                 drift_weight: float = 0.0):
        self.off_axis_weight, self.effort_weight, self.iterations = off_axis_weight, effort_weight, iterations
        self.drift_weight = drift_weight

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        pass

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        p = env.privileged()
        m = p["torque_matrix"] * p["precision"][:, None, :]
        f = allocate_forces(m, -p["tremor_torque"], env.tremor_mask, env.f_max, self.off_axis_weight, self.effort_weight,
                            self.iterations, drift_rows(obs, env, m, self.drift_weight), env.axis_weights)
        return forces_to_actions(f, env.f_max)


class OnlineAR:
    """One-step-ahead prediction of C channels of N envs by an autoregressive model of order p,
    fitted online by recursive least squares with forgetting λ (x[k] ≈ w · (x[k−1], …, x[k−p]))."""

    def __init__(self, num_envs: int, channels: int, order: int, forgetting: float):
        self.num_envs, self.order, self.forgetting = num_envs, order, forgetting
        self._w = np.zeros((num_envs, channels, order))  # AR coefficients
        self._p = np.broadcast_to(np.eye(order) * 10.0, (num_envs, channels, order, order)).copy()
        self._h = np.zeros((num_envs, channels, order))  # the last p samples, newest first

    def clear(self, ids: np.ndarray) -> None:
        """Forget the model and the samples of envs ``ids`` (a new episode)."""
        self._w[ids] = 0.0
        self._p[ids] = np.eye(self.order) * 10.0
        self._h[ids] = 0.0

    def step(self, x_new: np.ndarray, live: np.ndarray, fit: np.ndarray) -> np.ndarray:
        """Take the newest sample x_new [N, C] where ``live`` [N] (refit the model on it where ``fit``
        [N]: it has p samples before it) and return the prediction of the next sample [N, C]."""
        x = self._h
        px = (self._p @ x[..., None])[..., 0]
        g = px / (self.forgetting + (x * px).sum(-1, keepdims=True))
        err = x_new - (self._w * x).sum(-1)
        upd = (live & fit)[:, None, None]
        self._w = np.where(upd, self._w + g * err[..., None], self._w)
        p_new = (self._p - g[..., :, None] * px[..., None, :]) / self.forgetting
        self._p = np.where(upd[..., None], p_new, self._p)
        self._h = np.where(live[:, None, None], np.concatenate([x_new[..., None], x[..., :-1]], axis=-1), x)
        return (self._w * self._h).sum(-1)


class ClassicalController:
    """Disturbance observer + high-pass (``pipeline.sim.estimators.TremorTorqueObserver``) + RLS
    autoregressive one-step prediction + bounded LS allocation."""

    def __init__(
        self,
        highpass_hz: float = 1.0,
        ar_order: int = 6,
        forgetting: float = 0.98,
        gain: float = 1.0,
        warmup_steps: int = 10,
        off_axis_weight: float = 0.3,
        effort_weight: float = 1e-4,
        iterations: int = 60,
        wrist_observer: bool = True,
    ):
        self.wrist_observer = wrist_observer
        self.highpass_hz, self.order, self.forgetting = highpass_hz, ar_order, forgetting
        self.gain, self.warmup = gain, warmup_steps
        self.alloc = dict(off_axis_weight=off_axis_weight, effort_weight=effort_weight, iterations=iterations)
        self._ar: OnlineAR | None = None
        self._observer: TremorTorqueObserver | None = None

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        self._ar = OnlineAR(num_envs, _N_MEAS, self.order, self.forgetting)  # on the high-passed τ̂
        self._observer = None  # built at the first act (it needs the environment's model)

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        if env.config.observation.mode != "sensor":
            raise ValueError("the classical controller needs observation.mode = sensor")
        n = obs.shape[0]
        if self._ar is None or self._ar.num_envs != n:
            self.reset(n)
        if self._observer is None:
            self._observer = TremorTorqueObserver(n, env.dt, env.nominal_anatomy, env.exo, self.highpass_hz,
                                                  self.wrist_observer)
        k = env.episode_step
        if (k == 0).any():
            self._ar.clear(k == 0)
            self._observer.clear(k == 0)
        ob = env.obs_buffer
        ang = ob.view(obs, "angle").astype(float) * ANGLE_SCALE  # [N, H, 5] newest first, rad
        rate = ob.view(obs, "rate").astype(float) * RATE_SCALE  # rad/s
        force_prev = ob.view(obs, "force")[:, 0].astype(float) * env.f_max  # F(t−1), N
        tau_hat, h_new = self._observer.update(ang[:, 0], rate[:, 0], ang[:, 1], rate[:, 1], force_prev, k)
        tau_pred = np.zeros((n, N_JOINTS))
        tau_pred[:, :_N_MEAS] = self.gain * self._ar.step(h_new, k >= 1, k >= 2)  # one step ahead: step k
        tau_pred[k < self.warmup] = 0.0
        self.last = {"tau_hat": tau_hat, "tau_pred": tau_pred}  # diagnostics, N·m (steps k−1, k)
        f = allocate_forces(self._observer.torque_matrix, -tau_pred, env.tremor_mask, env.f_max,
                            axis_weights=env.axis_weights, **self.alloc)
        return forces_to_actions(f, env.f_max)


class PredictiveController:
    """RLS autoregressive one-step prediction of the observed tremor torque + bounded LS allocation
    (``paper`` observation: its ``tremor`` block holds τ_t of the last step, N·m / max tremor torque).

    ``drift_weight`` β > 0 adds the oracle's slow-torque balance (``drift_rows``) on the nominal
    geometry, fed by the observation's ``slow_torque`` block (docs/results.md measures what it buys).
    """

    def __init__(self, ar_order: int = 6, forgetting: float = 0.98, gain: float = 1.0, warmup_steps: int = 10,
                 off_axis_weight: float = 0.3, effort_weight: float = 1e-4, iterations: int = 60,
                 drift_weight: float = 0.0):
        self.order, self.forgetting, self.gain, self.warmup = ar_order, forgetting, gain, warmup_steps
        self.alloc = dict(off_axis_weight=off_axis_weight, effort_weight=effort_weight, iterations=iterations)
        self.drift_weight = drift_weight
        self._ar: OnlineAR | None = None

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        self._ar = OnlineAR(num_envs, N_JOINTS, self.order, self.forgetting)

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        if "tremor" not in env.obs_buffer.blocks:
            raise ValueError("the predictive controller needs observation.mode = paper (its tremor block)")
        n = obs.shape[0]
        if self._ar is None or self._ar.num_envs != n:
            self.reset(n)
        k = env.episode_step
        if (k == 0).any():
            self._ar.clear(k == 0)
        tau_last = env.obs_buffer.view(obs, "tremor")[:, 0].astype(float) * env.max_tremor_torque  # τ_t(k−1), N·m
        tau_pred = self.gain * self._ar.step(tau_last, k >= 1, k >= 2)  # step k
        tau_pred[k < self.warmup] = 0.0
        m = env.exo.torque_matrix(env.device_pose())
        f = allocate_forces(m, -tau_pred, env.tremor_mask, env.f_max, extra=drift_rows(obs, env, m, self.drift_weight),
                            axis_weights=env.axis_weights, **self.alloc)
        return forces_to_actions(f, env.f_max)


CONTROLLERS = {"none": NoneController, "oracle": OracleController, "classical": ClassicalController,
               "predictive": PredictiveController}
#: The observation mode a baseline reads (the others read none, or only privileged data).
OBSERVATION_NEEDED = {"classical": "sensor", "predictive": "paper"}
#: Each observation mode's own baseline (``baseline`` in the residual and teacher settings).
BASELINE_OF_MODE = {mode: name for name, mode in OBSERVATION_NEEDED.items()}


def make_controller(name: str, env: Any = None, **kw: Any) -> Controller:
    """A baseline by name (``none``, ``oracle``, ``classical``, ``predictive``), reset for ``env.num_envs`` envs."""
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; expected one of {sorted(CONTROLLERS)}")
    ctrl = CONTROLLERS[name](**kw)
    if env is not None:
        need = OBSERVATION_NEEDED.get(name)
        if need and env.config.observation.mode != need:
            raise ValueError(f"the {name} controller needs an environment with observation.mode = {need}")
        ctrl.reset(env.num_envs)
    return ctrl
