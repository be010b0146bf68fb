"""Observations of the batched environment: layouts, normalisation, history buffers.

An observation is built *after* a step, for the action about to be chosen, from only what has
happened by then: at decision time t (t steps taken in the episode) the newest force and tremor
samples are those of step t−1 (applied over [t−1, t)); the tremor torque of step t, which the
chosen action will meet, is never in it (docs/model.md §8.3). Histories are newest first. Before an
episode's first step the force and tremor histories are 0 (the device starts relaxed, nothing has
been applied) and the pose histories repeat the initial pose. float32, shape [N, dim].

``mode: paper`` — the paper's values (§2.2.3); the default history lengths give its 80:

| block | per sample | samples | normalised as |
| --- | --- | --- | --- |
| force | 7 delivered cable forces F(t−1) … F(t−H_F), N | ``force_history`` (3) | F / F_max ∈ [0, 1] |
| tremor | 7 tremor torques τ(t−1) … τ(t−H_τ), N·m | ``tremor_history`` (3) | τ / max tremor torque of the axis |
| cable | 7 cable path lengths (anchor → guides → attachment) at poses t … t−H_p+1, m ("actuator end positions") | ``pose_history`` (2) | (L − L at the zero pose) / 0.25 m |
| joint | shoulder, elbow, wrist centre and hand centre of mass, 4 × (x, y, z) m, torso frame | ``pose_history`` (2) | (p − shoulder centre) / 0.88 m |
| slow_torque | 7 joints: the exoskeleton torque low-passed (first order, ``sim.env.slow_torque_hz``) up to step t−1, N·m | 1 (``slow_torque: true``) | as the static deviation it holds, K⁻¹·s / 1° (K the nominal stiffness) |

The ``slow_torque`` block (ours, also in sensor mode; ``experiment=paper`` drops it) is
the state of the reward's drift term (``pipeline.sim.reward``): s ← α·s + (1 − α)·τ_exo after every
step, α = exp(−2π f_c dt), 0 at the episode start; τ_exo = M(pose, shifts)·F is what a device that
knows its forces and geometry computes. With it in the observation the drift term is Markov.

The paper does not list how its 38 position values split; ours are 2 × (7 lengths + 12 joint
coordinates) = 38, so that the paper's layout (``experiment=paper``) is 21 + 21 + 38 = 80.
The default config keeps a longer tremor history (6): two harmonics need ≥ 4 past samples to be
predicted one step ahead.

``mode: sensor`` — what a worn device could measure (IMUs and the actuators' load cells), with no
knowledge of the reference, the deviation or the tremor torque:

| block | per sample | samples | normalised as |
| --- | --- | --- | --- |
| angle | measured joint angles SFE, SAA, SEIR, EFE, FPS (q_ref + q + noise), rad | ``sensor_history`` (4) | / (π/2) |
| rate | measured joint rates (q̇_ref + q̇ + noise), rad/s | ``sensor_history`` (4) | / 5 rad/s |
| force | delivered cable forces F(t−1) …, N | ``force_history`` (3) | F / F_max |
| mask | tremor-axis mask, 7 × {0, 1} | 1 | as is |
| tremor_estimate | the tremor torque that acted over each past step about SFE, SAA, SEIR, EFE, FPS, as the device estimates it from the rows above (``pipeline.sim.estimators``: a disturbance observer on the nominal anatomy, high-passed), N·m (``tremor_estimate: true``; ours) | ``tremor_history`` (6) | / max tremor torque of the axis |
| slow_torque | as in paper mode | 1 | K⁻¹·s / 1° |

Noise: white Gaussian, ``angle_noise_deg`` (deg) and ``rate_noise`` (rad/s) 1σ per sample, drawn
per episode from the episode's rng (so identical for every controller). ``observation_layout()``
returns a name for every column, e.g. ``force[t-1].elbow_front``, ``angle[t].EFE``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.arm import FOREARM_LENGTH, JOINTS, MEASURED_JOINTS, SHOULDER_CENTRE, UPPER_ARM_LENGTH

MODES = ("paper", "sensor")
ANGLE_SCALE = np.pi / 2  # rad
RATE_SCALE = 5.0  # rad/s
SLOW_SCALE = np.pi / 180.0  # rad: the slow_torque block is the static deviation K⁻¹·s in degrees
CABLE_SCALE = 0.25  # m
POSITION_SCALE = UPPER_ARM_LENGTH + FOREARM_LENGTH  # m
JOINT_POINTS = ("shoulder", "elbow", "wrist", "hand")


@dataclass
class ObservationConfig:
    mode: str  # paper | sensor (module docstring)
    force_history: int  # samples of delivered force
    tremor_history: int  # samples of tremor torque (paper mode; the paper uses 3)
    pose_history: int  # poses of cable lengths and joint positions (paper mode)
    sensor_history: int  # samples of measured angles and rates (sensor mode)
    angle_noise_deg: float  # 1σ measurement noise of a joint angle, deg
    rate_noise: float  # 1σ measurement noise of a joint rate, rad/s
    slow_torque: bool  # the low-passed exoskeleton torque block (module docstring)
    tremor_estimate: bool  # sensor mode: the estimated tremor torque's history (module docstring)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"observation.mode must be one of {MODES}, got {self.mode!r}")
        for name in ("force_history", "tremor_history", "pose_history", "sensor_history"):
            if getattr(self, name) < 1:
                raise ValueError(f"observation.{name} must be >= 1")
        if self.sensor_history < 2 and self.mode == "sensor":
            raise ValueError("observation.sensor_history must be >= 2 in sensor mode")


@dataclass(frozen=True)
class Block:
    name: str
    features: tuple[str, ...]
    history: int
    start: int
    stamps: tuple[str, ...]

    @property
    def size(self) -> int:
        return self.history * len(self.features)

    @property
    def columns(self) -> slice:
        return slice(self.start, self.start + self.size)


def _blocks(cfg: ObservationConfig, cable_names: tuple[str, ...]) -> list[Block]:
    past = lambda h: tuple(f"t-{i + 1}" for i in range(h))  # noqa: E731
    now = lambda h: ("t",) + tuple(f"t-{i}" for i in range(1, h))  # noqa: E731
    joint_xyz = tuple(f"{p}_{c}" for p in JOINT_POINTS for c in "xyz")
    if cfg.mode == "paper":
        spec = [
            ("force", cable_names, cfg.force_history, past(cfg.force_history)),
            ("tremor", JOINTS, cfg.tremor_history, past(cfg.tremor_history)),
            ("cable", cable_names, cfg.pose_history, now(cfg.pose_history)),
            ("joint", joint_xyz, cfg.pose_history, now(cfg.pose_history)),
        ]
    else:
        spec = [
            ("angle", MEASURED_JOINTS, cfg.sensor_history, now(cfg.sensor_history)),
            ("rate", MEASURED_JOINTS, cfg.sensor_history, now(cfg.sensor_history)),
            ("force", cable_names, cfg.force_history, past(cfg.force_history)),
            ("mask", JOINTS, 1, ("",)),
        ]
        if cfg.tremor_estimate:
            spec.append(("tremor_estimate", MEASURED_JOINTS, cfg.tremor_history, past(cfg.tremor_history)))
    if cfg.slow_torque:
        spec.append(("slow_torque", JOINTS, 1, ("t-1",)))
    blocks, start = [], 0
    for name, feats, hist, stamps in spec:
        blocks.append(Block(name, tuple(feats), hist, start, stamps))
        start += hist * len(feats)
    return blocks


class ObservationBuffer:
    """The observation of N environments, stored as history blocks inside one [N, dim] array.

    Per step: write each history block's newest sample (normalised, float64) into ``slot(name)``
    [N, features], then ``advance()`` shifts every history block by one sample, inserts the
    newest (as float32) and returns a fresh copy of the observation: one gather for all blocks
    (static blocks such as ``mask`` keep their values). ``push(name, values)`` does the same for
    one block. ``fill(ids, name, values)`` sets every sample of those envs (episode start).
    ``view(obs, name)`` → [N, history, features] (newest first) of any obs array.
    """

    STATIC = ("mask",)  # blocks that do not advance with the steps

    def __init__(self, cfg: ObservationConfig, num_envs: int, cable_names: tuple[str, ...]):
        self.config = cfg
        self.blocks = {b.name: b for b in _blocks(cfg, cable_names)}
        self.dim = sum(b.size for b in self.blocks.values())
        stepped = [b for b in self.blocks.values() if b.name not in self.STATIC]
        width = sum(len(b.features) for b in stepped)
        self._stage = np.zeros((num_envs, width))  # the newest samples, float64, one slot per stepped block
        self._store = np.zeros((num_envs, self.dim + width), dtype=np.float32)  # [observation | newest]
        self._slot_start, self._gather = {}, np.arange(self.dim)  # obs column c ← store column gather[c]
        off = 0
        for b in stepped:
            f = len(b.features)
            self._slot_start[b.name] = off
            self._gather[b.start + f : b.start + b.size] = np.arange(b.start, b.start + b.size - f)
            self._gather[b.start : b.start + f] = np.arange(self.dim + off, self.dim + off + f)
            off += f
        self._bind()

    def _bind(self) -> None:
        """Views into the arrays (rebuilt after unpickling: views do not survive it)."""
        self.data = self._store[:, : self.dim]
        self._newest = self._store[:, self.dim :]
        self._views = {n: self.view(self.data, n) for n in self.blocks}
        self._slots = {n: self._stage[:, s : s + len(self.blocks[n].features)] for n, s in self._slot_start.items()}

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        for key in ("data", "_newest", "_views", "_slots"):
            del state[key]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._bind()

    def view(self, obs: np.ndarray, name: str) -> np.ndarray:
        b = self.blocks[name]
        return obs[..., b.columns].reshape(obs.shape[:-1] + (b.history, len(b.features)))

    def slot(self, name: str) -> np.ndarray:
        """[N, features] float64, where this step's newest sample of block ``name`` is written."""
        return self._slots[name]

    def advance(self) -> np.ndarray:
        """Shift the history blocks, insert their slots' samples; a copy of the new observation [N, dim]."""
        self._newest[...] = self._stage
        obs = self._store.take(self._gather, axis=1)
        self.data[...] = obs
        return obs

    def push(self, name: str, values: np.ndarray) -> None:
        v = self._views[name]
        if v.shape[1] > 1:
            v[:, 1:] = v[:, :-1].copy()
        v[:, 0] = values

    def fill(self, ids: np.ndarray, name: str, values: np.ndarray | float) -> None:
        v = self._views[name]
        v[ids] = np.asarray(values, dtype=np.float32)[:, None] if np.ndim(values) else values

    def layout(self) -> list[str]:
        names = []
        for b in self.blocks.values():
            for stamp in b.stamps:
                names.extend(f"{b.name}[{stamp}].{f}" if stamp else f"{b.name}.{f}" for f in b.features)
        return names


def joint_features(points: np.ndarray) -> np.ndarray:
    """[N, 12] normalised joint positions from [N, 4, 3] m (torso frame)."""
    return ((points - SHOULDER_CENTRE) / POSITION_SCALE).reshape(points.shape[0], -1)
