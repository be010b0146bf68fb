"""Per-episode training statistics, gathered by a vector-env wrapper from each step's ``info``.

``EpisodeStats`` passes every call through to the environment and, for each copy, accumulates the
step's reward, its unweighted reward terms (``info["reward_terms"]``), the delivered forces and the
joint deviations with and without the exoskeleton (``info["deviation"]``, ``info["deviation_free"]``,
rad). When an episode ends it appends one summary (``EpisodeSummary``) to ``completed``, which the
training loop drains. Being part of the environment, it is pickled with it into training
checkpoints, so a resumed run reports the episodes it was in the middle of.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from gymnasium.vector import VectorWrapper

from pipeline.arm import JOINTS
from pipeline.signal import tremor_power_reduction, voluntary_deviation_deg


@dataclass
class EpisodeSummary:
    """One finished training episode (suppression and voluntary RMS on the tremor axes)."""

    env_index: int
    group: int
    length: int
    episode_return: float
    terms: dict[str, float]  # mean per step of each unweighted reward term
    suppression: dict[str, float]  # tremor-band (3-13 Hz) power removed on each tremor axis, fraction
    voluntary_rms_deg: dict[str, float]  # RMS of the < 2 Hz deviation on each tremor axis, deg
    mean_force_n: float  # mean over steps of the summed delivered force, N


@dataclass
class _Track:
    rewards: list[float] = field(default_factory=list)
    terms: dict[str, list[float]] = field(default_factory=dict)
    deviation: list[np.ndarray] = field(default_factory=list)
    deviation_free: list[np.ndarray] = field(default_factory=list)
    force: list[float] = field(default_factory=list)
    group: int = 0


class EpisodeStats(VectorWrapper):
    """Record per-episode statistics of a SAME_STEP-autoreset vector env (module doc)."""

    def __init__(self, env, axes: np.ndarray, rate_hz: float, band: tuple[float, float] = (3.0, 13.0)):
        super().__init__(env)
        self.axes = np.asarray(axes, dtype=np.int64)  # indices into JOINTS of the tremor axes
        self.rate_hz = float(rate_hz)
        self.band = band
        self._tracks = [_Track() for _ in range(self.num_envs)]
        self.completed: list[EpisodeSummary] = []

    def reset(self, *, seed=None, options=None):
        self._tracks = [_Track() for _ in range(self.num_envs)]
        return self.env.reset(seed=seed, options=options)

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(actions)
        dev, dev_free = info["deviation"][:, self.axes], info["deviation_free"][:, self.axes]
        terms = info.get("reward_terms", {})
        force = info["forces"].sum(axis=1) if "forces" in info else np.zeros(self.num_envs)
        groups = info.get("group", np.zeros(self.num_envs, dtype=np.int64))
        for i, track in enumerate(self._tracks):
            track.rewards.append(float(reward[i]))
            for name, values in terms.items():
                track.terms.setdefault(name, []).append(float(values[i]))
            track.deviation.append(dev[i].copy())
            track.deviation_free.append(dev_free[i].copy())
            track.force.append(float(force[i]))
            track.group = int(groups[i])
        for i in np.flatnonzero(np.logical_or(terminated, truncated)):
            self.completed.append(self._summarise(int(i), self._tracks[i]))
            self._tracks[i] = _Track()
        return obs, reward, terminated, truncated, info

    def drain(self) -> list[EpisodeSummary]:
        """The episodes finished since the last call."""
        done, self.completed = self.completed, []
        return done

    def _summarise(self, i: int, t: _Track) -> EpisodeSummary:
        names = [JOINTS[a] for a in self.axes]
        dev, dev_free = np.asarray(t.deviation), np.asarray(t.deviation_free)
        enough = len(dev) >= 16  # a diverged episode may be too short for a spectrum
        nan = np.full(len(names), np.nan)
        supp = tremor_power_reduction(dev, dev_free, self.rate_hz, self.band)[0] / 100.0 if enough else nan
        vol = voluntary_deviation_deg(dev, self.rate_hz) if enough else nan
        return EpisodeSummary(
            env_index=i, group=t.group, length=len(t.rewards), episode_return=float(np.sum(t.rewards)),
            terms={k: float(np.mean(v)) for k, v in t.terms.items()},
            suppression=dict(zip(names, map(float, supp))),
            voluntary_rms_deg=dict(zip(names, map(float, vol))),
            mean_force_n=float(np.mean(t.force)),
        )
