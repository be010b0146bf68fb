"""``TremorExo-v0``: one arm–tremor–exoskeleton episode as a ``gymnasium.Env``.

A thin wrapper on the batched core (``pipeline.sim.vector_env``) with N = 1 and no autoreset:
the physics, observation, reward and info are the core's (see its docstring), with the leading
env axis removed (info arrays [7] / scalars, ``reward_terms`` floats). Registered on
``import pipeline.sim``::

    env = gymnasium.make("TremorExo-v0", references=refs_or_paths, sim_cfg=params["sim"],
                         ranges="test", case="SAA-EFE", assignment="cyclic", render_mode="rgb_array")

``references`` defaults to ``processed/reference``. ``reset(seed=s)`` restarts the episode counter
(``info["episode_index"]``, 0 for the first episode after it): episode e after seed s is the same
whatever the actions. ``info["episode"]`` is left to gymnasium's ``RecordEpisodeStatistics`` and
Stable-Baselines3's ``Monitor``, which put the episode's return and length there.
``env.unwrapped.core`` is the batched env, for controllers (``pipeline.sim.baselines``) and
``privileged()``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from pipeline.arm import N_JOINTS
from pipeline.sim.vector_env import TremorExoVectorEnv, make_vector_env

DEFAULT_REFERENCES = Path("processed/reference")


def _first(info: dict[str, Any]) -> dict[str, Any]:
    """The batched info of env 0: arrays lose their env axis, [N] arrays become Python scalars."""
    out = {}
    for key, value in info.items():
        if isinstance(value, dict):
            out[key] = {k: v[0].item() for k, v in value.items()}
        else:
            out[key] = value[0] if value.ndim > 1 else value[0].item()
    return out


class TremorExoEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(
        self,
        references: Any = DEFAULT_REFERENCES,
        sim_cfg: Any = None,
        ranges: str = "train",
        case: str | None = None,
        assignment: str | None = None,
        seed: int = 0,
        render_mode: str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.core: TremorExoVectorEnv = make_vector_env(
            references, sim_cfg, 1, ranges, seed, case, assignment, autoreset_mode=AutoresetMode.DISABLED
        )
        self.render_mode = render_mode
        self.observation_space = self.core.single_observation_space
        self.action_space = self.core.single_action_space
        self._action = np.zeros((1, self.core.n_cables))  # float64: the core's arithmetic stays in one dtype
        self._episode_src: dict | None = None  # the core's per-episode info that _episode_info was made from
        self._episode_info: dict[str, Any] = {}
        self._mask = np.zeros(N_JOINTS, dtype=bool)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self.core.reset(seed=seed)
        return obs[0], {"q_ref": info["q_ref"][0], **self._per_episode(), "tremor_mask": self._mask.copy()}

    def step(self, action):
        self._action[0] = action
        s = self.core._advance(self._action)  # the core's step without its batched info: _first of it, built directly
        p = s.physics
        state, joints = p.state[0], p.joints
        info = {
            "tremor_torque": p.tremor_torque[0],
            "exo_torque": p.exo_torque[0],
            "deviation": state[0, :N_JOINTS],
            "deviation_free": state[1, :N_JOINTS],
            "q_ref": p.q_ref[0],
            "forces": p.forces[0],
            "hand_pos": joints[0, 3],
            "hand_pos_free": joints[1, 3],
            **self._per_episode(),
            "tremor_mask": self._mask.copy(),
            "step": p.step.item(),
            "reward_terms": dict(zip(self.core.reward_fn.terms, s.terms[0].tolist())),
        }
        return s.obs[0], s.reward.item(), p.terminated.item(), p.truncated.item(), info

    def _per_episode(self) -> dict[str, Any]:
        """``_first`` of the core's per-episode info entries (redone only when the core resets).

        Its ``tremor_mask`` is shared: callers put a copy of ``self._mask`` in each info."""
        src = self.core._episode_info
        if src is not self._episode_src:
            self._episode_src, self._episode_info = src, _first(src)
            self._mask = self._episode_info["tremor_mask"]
        return self._episode_info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        return self.core.render()[0]

    def close(self):
        self.core.close()

    def privileged(self) -> dict[str, np.ndarray]:
        return _first(self.core.privileged())

    def observation_layout(self) -> list[str]:
        return self.core.observation_layout()
