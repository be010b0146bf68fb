"""Autoreset: what the batched environment does where an episode ended (gymnasium's three modes).

Each mode is a small object with ``step(env, actions)`` (the env's ``step``: one ``env.advance``
and the restarts around it) and ``reset(ids)`` (those envs were reset by hand); the env's
``metadata["autoreset_mode"]`` says which:

- ``SameStep`` (``SAME_STEP``, default; training): where an episode ended, the returned obs is
  already the *new* episode's first observation, and ``info["final_obs"]`` [N, dim] holds the
  ended episode's last one (rows valid where ``info["_final_obs"]``; both keys present only on
  steps where some episode ended).
- ``NextStep`` (``NEXT_STEP``, gymnasium's default, which its vector observation wrappers such as
  ``NormalizeObservation`` require): an ended env returns its last obs; on the next step it
  ignores its action and restarts: first obs, reward 0, not terminated or truncated, its info rows
  those of a reset (zero torques, forces and deviations, ``step`` −1, hand on the reference).
- ``Disabled`` (``DISABLED``): ended envs wait for ``reset(options={"reset_mask": mask})`` (or
  ``reset_envs``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode


class SameStep:
    mode = AutoresetMode.SAME_STEP

    def step(self, env: Any, actions: np.ndarray):
        obs, reward, terminated, truncated, info = env.advance(actions)
        done = terminated | truncated
        if done.any():
            info["final_obs"] = obs
            info["_final_obs"] = done
            env.reset_envs(np.flatnonzero(done))
            obs = env.obs_buffer.data.copy()
        return obs, reward, terminated, truncated, info

    def reset(self, ids: np.ndarray) -> None:
        pass


class NextStep:
    mode = AutoresetMode.NEXT_STEP

    def __init__(self, num_envs: int):
        self.pending = np.zeros(num_envs, dtype=bool)  # envs that restart on the next step

    def step(self, env: Any, actions: np.ndarray):
        restart = np.flatnonzero(self.pending)
        env.plant.rewind(restart)  # their ignored step stays inside their arrays; reset_envs discards it
        obs, reward, terminated, truncated, info = env.advance(actions)
        if restart.size:
            env.reset_envs(restart)
            obs = env.obs_buffer.data.copy()
            reward[restart], terminated[restart], truncated[restart] = 0.0, False, False
            _restart_info(env, info, restart)
        self.pending = terminated | truncated
        return obs, reward, terminated, truncated, info

    def reset(self, ids: np.ndarray) -> None:
        self.pending[ids] = False


class Disabled:
    mode = AutoresetMode.DISABLED

    def step(self, env: Any, actions: np.ndarray):
        return env.advance(actions)

    def reset(self, ids: np.ndarray) -> None:
        pass


def _restart_info(env: Any, info: dict[str, Any], ids: np.ndarray) -> None:
    """Rows ``ids`` of a step's info as those of a reset (``NextStep``)."""
    q_ref = env.plant.q_ref[env.plant.start[ids]]
    for key in ("tremor_torque", "exo_torque", "deviation", "deviation_free", "forces"):
        info[key][ids] = 0.0
    for terms in info["reward_terms"].values():
        terms[ids] = 0.0
    info["q_ref"][ids] = q_ref
    info["hand_pos"][ids] = info["hand_pos_free"][ids] = env.exo.joint_positions(q_ref)[:, 3]
    info["step"][ids] = -1
    info.update(env.episode_info())


def make_autoreset(mode: AutoresetMode | str, num_envs: int) -> SameStep | NextStep | Disabled:
    """The autoreset object of ``mode`` (an ``AutoresetMode`` or its value) for ``num_envs`` envs."""
    mode = AutoresetMode(mode)
    if mode is AutoresetMode.NEXT_STEP:
        return NextStep(num_envs)
    return SameStep() if mode is AutoresetMode.SAME_STEP else Disabled()
