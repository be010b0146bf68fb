"""Paired rollouts: every controller × every reference recording × N episodes, on the same seeds.

Round e (0 … episodes−1) resets the vector environment — one sub-environment per reference
recording — with seed ``cfg.seed + e``; anatomy, actuator and tremor draws depend only on that
seed, never on the actions, so every controller meets the same realisations (paired comparison).
Each sub-environment runs its recording from start to end once; steps after its episode ended
(autoreset) are discarded. An episode the environment ends early (``terminated``: the deviation
diverged) is kept, shorter, and marked ``diverged``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pipeline.evaluate.config import EvaluateConfig
from pipeline.evaluate.episode import Episode
from pipeline.sim.vector_env import make_vector_env


#: Per-step info arrays the environment must provide, [N, ...] each.
STEP_KEYS = ("tremor_torque", "exo_torque", "deviation", "deviation_free", "q_ref", "forces", "hand_pos", "hand_pos_free")


def _hand_reference(env: Any, q_ref: np.ndarray) -> np.ndarray:
    """Hand centre of mass [T, 3] (m, torso frame) on the reference trajectory, by the environment's
    own kinematics (the point ``hand_pos`` reports)."""
    return env.exo.joint_positions(q_ref)[:, 3]


def run_round(
    env: Any,
    controller: Any,
    seed: int,
    controller_name: str,
    case: str,
    episode: int,
    references: Sequence[Any],
    train_seed: int | None = None,
) -> list[Episode]:
    """One episode of every sub-environment of ``env`` under ``controller``; returns one Episode each.

    ``train_seed`` labels the episodes of a trained controller with its training seed.
    """
    n = env.num_envs
    obs, info = env.reset(seed=seed)
    controller.reset(n, seed)
    ref_index = np.asarray(info["reference_index"], dtype=int).copy()
    masks = np.asarray(info["tremor_mask"], dtype=bool).copy()
    steps: list[dict[str, np.ndarray]] = []
    length = np.zeros(n, dtype=int)  # steps in each env's episode
    done = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    while not done.all():
        actions = controller.act(obs, env)
        obs, _, terminated, truncated, info = env.step(np.asarray(actions, dtype=np.float32))
        missing = [k for k in STEP_KEYS if k not in info]
        if missing:
            raise KeyError(f"environment info lacks {missing}; evaluation needs {list(STEP_KEYS)}")
        steps.append({k: np.array(info[k], dtype=float) for k in STEP_KEYS})
        ended = (np.asarray(terminated) | np.asarray(truncated)) & ~done
        length[ended] = len(steps)
        diverged |= np.asarray(terminated) & ~done
        done |= ended
    series = {k: np.stack([s[k] for s in steps], axis=1) for k in STEP_KEYS}  # [N, T, ...]
    episodes = []
    for i in range(n):
        arrays = {k: v[i, : length[i]] for k, v in series.items()}
        ref = references[ref_index[i]]
        episodes.append(Episode(
            controller=controller_name, case=case, episode=episode, recording=ref.name, movement=ref.movement,
            dt=float(ref.dt), diverged=bool(diverged[i]), tremor_mask=masks[i],
            hand_ref=_hand_reference(env, arrays["q_ref"]), train_seed=train_seed, **arrays))
    return episodes


def make_env(references: Sequence[Any], sim_cfg: Any, case: str, cfg: EvaluateConfig) -> Any:
    """The evaluation vector environment: env i plays recording i, ``cfg.ranges`` randomisation."""
    return make_vector_env(references, sim_cfg, num_envs=len(references), ranges=cfg.ranges, seed=cfg.seed,
                           case=case, assignment="fixed")
