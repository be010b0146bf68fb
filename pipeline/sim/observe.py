"""What the environment observes of its plant: the two observation modes, written into an ``ObservationBuffer``.

The layouts, their normalisation and the buffer are ``pipeline.sim.observation``'s; a mode here
fills the blocks from the plant (``pipeline.sim.plant``) at a reset (``reset``) and after every
step (``write``), and knows the pose the device can know (``device_pose``). Both write the
delivered forces and, where the layout holds it, the slow torque K⁻¹·s.

- ``PaperMode``: the past tremor torques, cable path lengths and joint positions (privileged: a
  worn device cannot measure them).
- ``SensorMode``: IMU-like joint angles and rates of the five measured joints, q_ref + q (+ q̇)
  plus white noise drawn once per episode from the episode's rng (the same for every controller),
  the tremor-axis mask and, with ``tremor_estimate``, the tremor torque the device estimates from
  them (``pipeline.sim.estimators.TremorTorqueObserver``).

``write`` is on the step's hot path: in-place ufuncs on operands of the exact shape.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from pipeline.arm import MEASURED_JOINTS, N_JOINTS, SHOULDER_CENTRE
from pipeline.sim.estimators import TremorTorqueObserver
from pipeline.sim.exo import CableExo, ExoGeometry
from pipeline.sim.observation import (
    ANGLE_SCALE,
    CABLE_SCALE,
    POSITION_SCALE,
    RATE_SCALE,
    SLOW_SCALE,
    ObservationBuffer,
    joint_features,
)
from pipeline.sim.plant import Plant, PlantStep

_N_MEAS = len(MEASURED_JOINTS)


def _exact(value: float | np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of ``shape`` (a constant at its operand's exact shape)."""
    return np.broadcast_to(np.asarray(value, dtype=float), shape).copy()


class _Mode(ABC):
    """The blocks both modes hold: delivered forces F / F_max and the slow torque K⁻¹·s / 1°."""

    def __init__(self, buffer: ObservationBuffer, plant: Plant):
        self.buffer, self.plant = buffer, plant
        n, nc = plant.n, plant.exo.n_cables
        self._slow = "slow_torque" in buffer.blocks
        self._f_max = _exact(plant.f_max, (n, nc))  # N
        self._slow_scale = _exact(SLOW_SCALE, (n, N_JOINTS))  # rad

    def reset(self, ids: np.ndarray, geo: ExoGeometry, rngs: Sequence[np.random.Generator]) -> None:
        """First observation of envs ``ids`` (no force applied yet), ``geo`` at their first pose."""
        self.buffer.fill(ids, "force", 0.0)
        if self._slow:
            self.buffer.fill(ids, "slow_torque", 0.0)

    def write(self, p: PlantStep) -> np.ndarray:
        """The observation after step ``p`` [N, dim] float32 (a fresh array)."""
        np.divide(p.forces, self._f_max, out=self.buffer.slot("force"))
        if self._slow:
            np.divide(p.state[:, 0, 21:], self._slow_scale, out=self.buffer.slot("slow_torque"))
        self._write_mode(p)
        return self.buffer.advance()

    @abstractmethod
    def _write_mode(self, p: PlantStep) -> None:
        """Write the mode's own blocks' newest samples after step ``p``."""

    @abstractmethod
    def device_pose(self) -> np.ndarray:
        """[N, 7] rad: the pose the device knows at the current step."""


class PaperMode(_Mode):
    """``observation.mode: paper``: past tremor torques, cable lengths and joint positions."""

    def __init__(self, buffer: ObservationBuffer, plant: Plant, exo: CableExo, max_tremor_torque: np.ndarray):
        super().__init__(buffer, plant)
        n, nc = plant.n, exo.n_cables
        self._cable_zero = exo.cable_lengths(np.zeros((1, N_JOINTS)))[0]  # m, path lengths at the zero pose
        self._max_tremor = _exact(max_tremor_torque, (n, N_JOINTS))  # N·m
        self._cable_zero_n, self._cable_scale = _exact(self._cable_zero, (n, nc)), _exact(CABLE_SCALE, (n, nc))  # m
        self._shoulder, self._position_scale = _exact(SHOULDER_CENTRE, (n, 4, 3)), _exact(POSITION_SCALE, (n, 4, 3))
        self._points = np.zeros((n, 4, 3))

    def reset(self, ids: np.ndarray, geo: ExoGeometry, rngs: Sequence[np.random.Generator]) -> None:
        super().reset(ids, geo, rngs)
        self.buffer.fill(ids, "tremor", 0.0)
        self.buffer.fill(ids, "cable", (geo.lengths - self._cable_zero) / CABLE_SCALE)
        self.buffer.fill(ids, "joint", joint_features(geo.joints))

    def _write_mode(self, p: PlantStep) -> None:
        ob, n = self.buffer, self.plant.n
        np.divide(p.tremor_torque, self._max_tremor, out=ob.slot("tremor"))
        length = p.lengths[:n]  # the arms' (in place: the info holds no lengths)
        np.divide(np.subtract(length, self._cable_zero_n, out=length), self._cable_scale, out=ob.slot("cable"))
        pts = np.subtract(p.joints[:n], self._shoulder, out=self._points)
        np.divide(pts, self._position_scale, out=ob.slot("joint").reshape(pts.shape))

    def device_pose(self) -> np.ndarray:
        """[N, 7] rad: the true pose (the observation holds the joint positions)."""
        return self.plant.pose()


class SensorMode(_Mode):
    """``observation.mode: sensor``: noisy measured angles and rates, and the tremor-axis mask."""

    def __init__(self, buffer: ObservationBuffer, plant: Plant, angle_noise_deg: float, rate_noise: float,
                 observer: TremorTorqueObserver | None = None, max_tremor_torque: np.ndarray | None = None):
        super().__init__(buffer, plant)
        n = plant.n
        self.observer = observer
        if observer is not None:
            self._estimate_scale = _exact(np.asarray(max_tremor_torque)[:_N_MEAS], (n, _N_MEAS))  # N·m
        self.angle_noise, self.rate_noise = np.deg2rad(angle_noise_deg), rate_noise  # rad, rad/s (1σ)
        self._noise = np.zeros((n, plant.max_len, 2 * _N_MEAS))  # each episode's [angle | rate] noise
        self._angle_scale, self._rate_scale = _exact(ANGLE_SCALE, (n, _N_MEAS)), _exact(RATE_SCALE, (n, _N_MEAS))
        self._meas = np.zeros((n, _N_MEAS))
        self._arange = np.arange(n)

    def reset(self, ids: np.ndarray, geo: ExoGeometry, rngs: Sequence[np.random.Generator]) -> None:
        """As ``_Mode.reset``; draws each episode's measurement noise from its rng."""
        super().reset(ids, geo, rngs)
        plant = self.plant
        for i, rng in zip(ids, rngs):
            n_steps = int(plant.last[i])
            noise = rng.standard_normal((n_steps + 1, 2 * _N_MEAS))
            noise[:, :_N_MEAS] *= self.angle_noise
            noise[:, _N_MEAS:] *= self.rate_noise
            self._noise[i, : n_steps + 1] = noise
        row = plant.start[ids] + plant.k[ids]
        x = plant.arm_state(ids)
        noise = self._noise[ids, plant.k[ids]]
        ang = plant.q_ref[row, :_N_MEAS] + x[:, :_N_MEAS] + noise[:, :_N_MEAS]
        rate = plant.qd_ref[row, :_N_MEAS] + x[:, N_JOINTS : N_JOINTS + _N_MEAS] + noise[:, _N_MEAS:]
        self.buffer.fill(ids, "angle", ang / ANGLE_SCALE)
        self.buffer.fill(ids, "rate", rate / RATE_SCALE)
        self.buffer.fill(ids, "mask", np.broadcast_to(plant.tremor_mask, (len(ids), N_JOINTS)).astype(np.float32))
        if self.observer is not None:
            self.observer.clear(ids)
            self.buffer.fill(ids, "tremor_estimate", 0.0)

    def _write_mode(self, p: PlantStep) -> None:
        ob, x = self.buffer, p.state[:, 0]
        if self.observer is not None:  # the measurements before this step's, still the newest in the buffer
            angle_prev = ob.view(ob.data, "angle")[:, 0].astype(float) * ANGLE_SCALE
            rate_prev = ob.view(ob.data, "rate")[:, 0].astype(float) * RATE_SCALE
        noise = self._noise[self._arange, self.plant.k]
        a = np.add(p.q_ref[:, :_N_MEAS], x[:, :_N_MEAS], out=self._meas)
        np.divide(np.add(a, noise[:, :_N_MEAS], out=a), self._angle_scale, out=ob.slot("angle"))
        v = np.add(self.plant.qd_ref[p.row, :_N_MEAS], x[:, N_JOINTS : N_JOINTS + _N_MEAS], out=a)
        np.divide(np.add(v, noise[:, _N_MEAS:], out=v), self._rate_scale, out=ob.slot("rate"))
        if self.observer is not None:  # as measured: float32, as the buffer holds the angles and rates
            angle = ob.slot("angle").astype(np.float32).astype(float) * ANGLE_SCALE
            rate = ob.slot("rate").astype(np.float32).astype(float) * RATE_SCALE
            _, estimate = self.observer.update(angle, rate, angle_prev, rate_prev, p.forces, self.plant.k)
            np.divide(estimate, self._estimate_scale, out=ob.slot("tremor_estimate"))

    def device_pose(self) -> np.ndarray:
        """[N, 7] rad: the measured angles of the five measured joints (the wrist at 0)."""
        q = np.zeros((self.plant.n, N_JOINTS))
        q[:, :_N_MEAS] = self.buffer.view(self.buffer.data, "angle")[:, 0] * ANGLE_SCALE
        return q


def make_observation_mode(buffer: ObservationBuffer, plant: Plant, exo: CableExo, max_tremor_torque: np.ndarray,
                          nominal_anatomy: tuple[np.ndarray, np.ndarray, np.ndarray]) -> _Mode:
    """The writer of ``buffer.config.mode``."""
    cfg = buffer.config
    if cfg.mode == "sensor":
        observer = TremorTorqueObserver(plant.n, plant.dt, nominal_anatomy, exo) if cfg.tremor_estimate else None
        return SensorMode(buffer, plant, cfg.angle_noise_deg, cfg.rate_noise, observer, max_tremor_torque)
    return PaperMode(buffer, plant, exo, max_tremor_torque)
