"""A quick check of a controller on held-out episodes: tremor suppression and voluntary RMS.

Used while tuning the training budget and by ``bench/training.py`` (the evaluation stage is the
reference for reported figures). Runs ``episodes`` episodes on the *test* randomisation ranges,
recordings assigned cyclically, and returns per-episode figures on the tremor axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from pipeline.arm import JOINTS
from pipeline.sim.vector_env import make_vector_env
from pipeline.train.config import case_axes
from pipeline.train.episodes import EpisodeStats


class ScriptedPolicy:
    """A ``controller.pt`` (observation → forces N) as a controller returning actions in [-1, 1]."""

    def __init__(self, module: Any, f_max: np.ndarray):
        self.module, self.f_max = module, np.asarray(f_max, dtype=np.float64)

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        pass

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        with torch.no_grad():
            forces = self.module(torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()
        return np.clip(2.0 * forces / self.f_max - 1.0, -1.0, 1.0)


def assess(controller: Any, references: list, sim: Any, case: str, episodes: int = 16,
           num_envs: int = 8, seed: int = 12345, ranges: str = "test") -> dict[str, np.ndarray]:
    """Per-episode ``suppression/<axis>`` (fraction) and ``voluntary_rms_deg/<axis>`` for ``controller``."""
    env = make_vector_env(references, sim, num_envs, ranges=ranges, seed=seed, case=case, assignment="cyclic")
    axes = case_axes(env.case)  # 'auto' resolved to the patient's axes
    stats = EpisodeStats(env, axes, rate_hz=1.0 / env.dt)
    obs, _ = stats.reset(seed=seed)
    controller.reset(num_envs, seed)
    done: list = []
    while len(done) < episodes:
        obs, *_ = stats.step(controller.act(obs, env))
        done.extend(stats.drain())
    done = done[:episodes]
    out: dict[str, np.ndarray] = {"return": np.array([e.episode_return for e in done])}
    for a in axes:
        name = JOINTS[a]
        out[f"suppression/{name}"] = np.array([e.suppression[name] for e in done])
        out[f"voluntary_rms_deg/{name}"] = np.array([e.voluntary_rms_deg[name] for e in done])
    env.close()
    return out


def summary(result: dict[str, np.ndarray]) -> str:
    parts = []
    for k, v in result.items():
        scale = 100.0 if k.startswith("suppression/") else 1.0
        unit = "%" if scale == 100.0 else ""
        parts.append(f"{k} median {scale * np.nanmedian(v):.1f}{unit} (q25 {scale * np.nanpercentile(v, 25):.1f})")
    return "; ".join(parts)
