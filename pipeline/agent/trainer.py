"""TD7's training loop for the K members of one ``TD7``, each over its own gymnasium ``VectorEnv``.

Member ``k`` has its own vector env ``envs[k]`` (SAME_STEP autoreset), env seed, uniform-action
RNG, exploration noise, checkpoint assessment and pending-update count, seeded from ``seeds[k]``;
all members step together (one batched ``act`` and ``store`` per vector step).

With SAME_STEP autoreset the observation returned for a finished environment is already the next
episode's first one; the last one of the finished episode is ``info["final_obs"][i]``, and that is
what is stored as the transition's next observation. Only ``terminated`` ends a return; a truncated
(time-limit) end is stored as not-done.

With ``cfg.use_checkpoints`` training is TD7's: a member's policy is held fixed while it is
assessed, and at the end of each of its assessments its pending updates (``updates_per_transition``
× transitions since its last ones) run in one burst. With several environments an episode may
straddle a burst; the assessment counts episodes as they end. The members' bursts at the end of a
step run together as ``max(n_k)`` batched updates in which member ``k`` is active for its first
``n_k``. Without checkpoints the updates run every step.

A teacher (``teachers[k]``, any object with ``act(obs, env) -> [N, A]`` actions in [-1, 1] for
member k's observations and its unwrapped environment, as a baseline controller of
``pipeline.sim.baselines`` has; called once per step) labels every transition with the
action it would take there, stored beside it for the agent's behaviour-cloning term
(``cfg.bc_weight``), and acts itself, with ``cfg.demo_noise``, during the ``start_steps`` warm-up
instead of uniform random actions: the replay starts with demonstrations.

``Trainer.run(n)`` does ``n`` vector steps (``n × num_envs`` transitions per member) and can be
called again to continue; ``state_dict()`` holds everything (agent, every member's loop, noise, RNG
and, by default, the pickled environments) so that a run resumed from it continues bit-for-bit on
CPU. Events (``EpisodeEnd``, ``Trained``, ``Checkpointed``, each naming its ``member``) go to the
``callback`` in member order; returning True from it stops ``run`` at the end of the current step.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
import torch
from gymnasium.vector import AutoresetMode

from pipeline.agent.checkpointing import CheckpointAssessor
from pipeline.agent.config import TD7Config
from pipeline.agent.noise import GaussianNoise, PinkNoise
from pipeline.agent.td7 import TD7


@dataclass
class EpisodeEnd:
    env_steps: int  # transitions collected so far by the member (all its envs)
    env_index: int
    group: int
    episode_return: float  # undiscounted sum of rewards
    length: int  # steps
    truncated: bool
    info: dict[str, Any] = field(default_factory=dict)  # the episode's last step info
    member: int = 0  # the member of the agent this episode belongs to


@dataclass
class Trained:
    env_steps: int
    training_steps: int  # gradient updates the member has done so far
    n_updates: int  # in this burst
    metrics: dict[str, Any]  # of the member's last update: 0-d tensors
    member: int = 0


@dataclass
class Checkpointed:
    env_steps: int
    training_steps: int
    min_return: float  # the minimum return that earned the checkpoint
    member: int = 0


Event = EpisodeEnd | Trained | Checkpointed


class Teacher(Protocol):
    """The actions [N, A] in [-1, 1] a teacher takes at a member's observations [N, obs_dim], given
    its (unwrapped) environment."""

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray: ...


def default_group_fn(info: dict[str, Any]) -> Any:
    """Movement group of each env from the vector ``info`` (key "group"); None → group 0."""
    return info.get("group")


def _env_info(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Env ``i``'s entries of a vector info dict (values where its ``_key`` mask is set)."""
    out = {}
    for k, v in info.items():
        if k.startswith("_"):
            continue
        mask = info.get(f"_{k}")
        if mask is not None and not mask[i]:
            continue
        out[k] = _env_info(v, i) if isinstance(v, dict) else v[i]
    return out


class _Member:
    """One member's share of the loop: its vector env, RNGs, exploration noise, checkpoint
    assessor, episode accounting and pending updates (the agent acts, stores and trains for all)."""

    def __init__(self, env: gym.vector.VectorEnv, cfg: TD7Config, seed: int,
                 group_fn: Callable[[dict[str, Any]], Any], noise_horizon: int | None):
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.SAME_STEP:
            raise ValueError(f"Trainer needs a VectorEnv with autoreset_mode=SAME_STEP, got {mode}")
        self.env, self.seed, self.group_fn = env, seed, group_fn
        self.n_envs = env.num_envs
        space = env.single_action_space
        self.low, self.high = np.asarray(space.low, np.float64), np.asarray(space.high, np.float64)
        self.action_dim = int(np.prod(space.shape))
        self.rng, noise_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        if cfg.noise_type == "pink":
            if noise_horizon is None:
                spec = getattr(env, "spec", None) or getattr(getattr(env, "envs", [None])[0], "spec", None)
                noise_horizon = getattr(spec, "max_episode_steps", None) or 1024
            self.noise = PinkNoise(self.n_envs, self.action_dim, noise_rng, noise_horizon, cfg.pink_beta)
        else:
            self.noise = GaussianNoise(self.n_envs, self.action_dim, noise_rng)
        self.assessor = CheckpointAssessor(cfg.checkpoint_reset_weight, cfg.steps_before_checkpointing,
                                           cfg.max_eps_early, cfg.max_eps_late)
        self.obs: np.ndarray | None = None
        self.groups = np.zeros(self.n_envs, dtype=np.int64)
        self.ep_return = np.zeros(self.n_envs)
        self.ep_length = np.zeros(self.n_envs, dtype=np.int64)
        self.episodes = 0
        self.pending = 0  # transitions since the last burst of updates (after start_steps)
        self.carry = 0.0  # fractional update left over

    def _read_groups(self, info: dict[str, Any], ids: np.ndarray) -> None:
        g = self.group_fn(info)
        if g is not None:
            self.groups[ids] = np.asarray(g, dtype=np.int64).reshape(-1)[ids]

    def reset(self) -> None:
        self.obs, info = self.env.reset(seed=self.seed)
        self.groups[:] = 0
        self._read_groups(info, np.arange(self.n_envs))
        self.noise.reset()

    def step(self, action: np.ndarray) -> tuple:
        """Step the env with ``action`` in [-1, 1] (rescaled to the Box bounds); the step's results
        and the stored next observations (the finished episodes' final ones)."""
        env_action = self.low + (action + 1.0) * 0.5 * (self.high - self.low)
        next_obs, reward, terminated, truncated, info = self.env.step(env_action.astype(self.env.single_action_space.dtype))
        final_obs = np.array(next_obs, copy=True)
        done_ids = np.flatnonzero(np.logical_or(terminated, truncated))
        for i in done_ids:
            final_obs[i] = info["final_obs"][i]
        self.ep_return += reward
        self.ep_length += 1
        return next_obs, reward, terminated, truncated, info, final_obs, done_ids

    def take_budget(self, updates_per_transition: float) -> int:
        """The updates now due: ``updates_per_transition`` × pending transitions, plus the carried fraction."""
        budget = self.pending * updates_per_transition + self.carry
        n = int(budget)
        self.carry, self.pending = budget - n, 0
        return n

    def advance(self, next_obs: np.ndarray, info: dict[str, Any], done_ids: np.ndarray) -> None:
        """End of a vector step: finished episodes' accounting and noise restart, then the next obs."""
        self.ep_return[done_ids] = 0.0
        self.ep_length[done_ids] = 0
        if done_ids.size:
            self.noise.reset(done_ids)
            self._read_groups(info, done_ids)
        self.obs = next_obs

    # --- state ---
    def state_dict(self, include_env: bool) -> dict[str, Any]:
        state = {
            "loop": {
                "obs": None if self.obs is None else np.array(self.obs, copy=True),
                "groups": self.groups.copy(), "ep_return": self.ep_return.copy(), "ep_length": self.ep_length.copy(),
                "episodes": self.episodes, "pending": self.pending, "carry": self.carry, "seed": self.seed,
            },
            "rng": self.rng.bit_generator.state,
            "noise": self.noise.state_dict(),
            "assessor": self.assessor.state_dict(),
        }
        if include_env:
            state["env"] = self._env_state()
        return state

    def _env_state(self) -> dict[str, Any]:
        try:
            return {"kind": "vector_env", "pickle": pickle.dumps(self.env)}
        except Exception as whole:  # noqa: BLE001 - a SyncVectorEnv holds unpicklable env factories
            envs = getattr(self.env, "envs", None)
            if envs is None:
                raise TypeError(f"the environment cannot be pickled for a resumable state: {whole}") from whole
            try:  # with SAME_STEP autoreset the sub-envs are all the state a SyncVectorEnv has
                return {"kind": "sub_envs", "pickle": pickle.dumps(list(envs))}
            except Exception as exc:  # noqa: BLE001
                raise TypeError(f"the environments cannot be pickled for a resumable state: {exc}") from exc

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict()``; the saved environment (state) replaces ``self.env``'s when it holds one."""
        loop = state["loop"]
        if len(loop["groups"]) != self.n_envs:
            raise ValueError(f"loop state has {len(loop['groups'])} envs, this trainer {self.n_envs}")
        self.obs = None if loop["obs"] is None else np.array(loop["obs"], copy=True)
        self.groups, self.ep_return, self.ep_length = (np.array(loop[k], copy=True) for k in ("groups", "ep_return", "ep_length"))
        for k in ("episodes", "pending", "carry", "seed"):
            setattr(self, k, loop[k])
        self.rng.bit_generator.state = state["rng"]
        self.noise.load_state_dict(state["noise"])
        self.assessor.load_state_dict(state["assessor"])
        if "env" in state:
            saved = pickle.loads(state["env"]["pickle"])
            if state["env"]["kind"] == "vector_env":
                self.env.close()
                self.env = saved
            else:
                if len(saved) != len(self.env.envs):
                    raise ValueError(f"saved state has {len(saved)} environments, this trainer {len(self.env.envs)}")
                for old in self.env.envs:
                    old.close()
                self.env.envs[:] = saved


class Trainer:
    """Collects transitions from ``envs[k]`` with member ``k`` of ``agent`` and trains all members.

    Args:
        envs: one SAME_STEP-autoreset VectorEnv per member, all with the same num_envs and spaces
            (Box action space: actions are rescaled from [-1, 1] to its bounds).
        agent: the members (``agent.k == len(envs)``; its ``n_groups`` must cover the groups
            ``group_fn`` returns).
        seeds: per member: env reset, random actions and exploration noise.
        group_fn: vector info → movement group per env (int [N]) or None (all 0); read at each
            episode start (reset info).
        noise_horizon: pink noise sequence length (default: the env's max_episode_steps or 1024).
        teachers: one ``Teacher`` per member (module docstring), or None; required with ``cfg.bc_weight > 0``.
    """

    def __init__(
        self,
        envs: Sequence[gym.vector.VectorEnv],
        agent: TD7,
        seeds: Sequence[int],
        group_fn: Callable[[dict[str, Any]], Any] = default_group_fn,
        noise_horizon: int | None = None,
        teachers: Sequence[Teacher] | None = None,
    ):
        if not len(envs) == len(seeds) == agent.k:
            raise ValueError(f"need one env and one seed per member: {len(envs)} envs, {len(seeds)} seeds, "
                             f"{agent.k} members")
        first = envs[0]
        if any((e.num_envs, e.single_observation_space, e.single_action_space)
               != (first.num_envs, first.single_observation_space, first.single_action_space) for e in envs):
            raise ValueError("all members' vector envs need the same num_envs, observation and action spaces")
        if teachers is not None and len(teachers) != agent.k:
            raise ValueError(f"need one teacher per member: {len(teachers)} teachers, {agent.k} members")
        if agent.cfg.bc_weight > 0 and teachers is None:
            raise ValueError("agent.bc_weight > 0 clones a teacher's actions: the trainer needs teachers")
        self.teachers = list(teachers) if teachers is not None else None
        self.agent, self.cfg = agent, agent.cfg
        self.members = [_Member(env, agent.cfg, int(s), group_fn, noise_horizon) for env, s in zip(envs, seeds)]
        self.seeds = [int(s) for s in seeds]
        self.n_envs = first.num_envs
        self.env_steps = 0  # transitions collected per member
        self.vector_steps = 0
        self._last_metrics: dict[str, torch.Tensor] = {}

    @property
    def envs(self) -> list[gym.vector.VectorEnv]:
        return [m.env for m in self.members]

    def run(self, num_steps: int, callback: Callable[[Event], bool | None] | None = None) -> int:
        """Do ``num_steps`` vector steps (or fewer if ``callback`` returns True); returns steps done."""
        for k in range(num_steps):
            if self.step(callback):
                return k + 1
        return num_steps

    def step(self, callback: Callable[[Event], bool | None] | None = None) -> bool:
        """One vector step of every member (and the bursts it triggers); True if the callback asked to stop."""
        cfg, agent, members = self.cfg, self.agent, self.members
        for m in members:
            if m.obs is None:
                m.reset()
        teacher = None  # the teacher's actions: demonstrations in the warm-up, labels with the cloning term
        if self.teachers is not None and (self.env_steps < cfg.start_steps or cfg.bc_weight > 0):
            teacher = np.stack([np.asarray(t.act(m.obs, m.env.unwrapped), dtype=np.float64)
                                for t, m in zip(self.teachers, members)])
        if self.env_steps < cfg.start_steps and teacher is not None:  # demonstrations
            noise = np.stack([m.rng.standard_normal((self.n_envs, m.action_dim)) for m in members])
            action = np.clip(teacher + cfg.demo_noise * noise, -1.0, 1.0)
        elif self.env_steps < cfg.start_steps:
            action = np.stack([m.rng.uniform(-1.0, 1.0, (self.n_envs, m.action_dim)) for m in members])
        else:
            std = agent.exploration_std
            noise = np.stack([std[k] * m.noise.sample() for k, m in enumerate(members)])
            action = agent.act(np.stack([m.obs for m in members]), noise)
        steps = [m.step(action[k]) for k, m in enumerate(members)]
        agent.store(np.stack([m.groups for m in members]), np.stack([m.obs for m in members]), action,
                    np.stack([s[1] for s in steps]), np.stack([s[5] for s in steps]), np.stack([s[2] for s in steps]),
                    teacher if self.cfg.bc_weight > 0 else None)
        before = self.env_steps
        self.env_steps += self.n_envs
        self.vector_steps += 1
        training = self.env_steps > cfg.start_steps

        # per member: episode ends up to the one whose assessment ends (checkpoint before the burst),
        # the burst, then the remaining episode ends (at most a checkpoint of the trained policy)
        events: list[list[Event]] = [[] for _ in members]
        after_burst: list[list[Any]] = [[] for _ in members]
        n_updates = np.zeros(len(members), dtype=np.int64)
        pre_checkpoint = np.zeros(len(members), dtype=bool)
        for k, (m, (_, _, _, truncated, info, _, done_ids)) in enumerate(zip(members, steps)):
            m.pending += max(0, self.env_steps - max(before, cfg.start_steps))
            burst_at = None
            for j, i in enumerate(done_ids):
                events[k].append(self._episode_end(k, int(i), truncated, info))
                if training and cfg.use_checkpoints:
                    decision = m.assessor.episode_end(m.ep_return[i])
                    if decision.checkpoint:
                        pre_checkpoint[k] = True
                        events[k].append(Checkpointed(self.env_steps, int(agent.training_steps[k]),
                                                      m.assessor.best_min_return, member=k))
                    if decision.train:
                        n_updates[k] = m.take_budget(cfg.updates_per_transition)
                        burst_at = j + 1
                        break
            if training and not cfg.use_checkpoints:
                n_updates[k] = m.take_budget(cfg.updates_per_transition)
                burst_at = len(done_ids)
            after_burst[k] = [] if burst_at is None else list(done_ids[burst_at:])
        if pre_checkpoint.any():
            agent.save_checkpoint(pre_checkpoint)
        trained = self._burst(n_updates)
        post_checkpoint = np.zeros(len(members), dtype=bool)
        for k, (m, (_, _, _, truncated, info, _, _)) in enumerate(zip(members, steps)):
            if trained[k] is not None:
                events[k].append(trained[k])
            for i in after_burst[k]:
                events[k].append(self._episode_end(k, int(i), truncated, info))
                decision = m.assessor.episode_end(m.ep_return[i])  # training is on: a burst ran
                if decision.checkpoint:
                    post_checkpoint[k] = True
                    events[k].append(Checkpointed(self.env_steps, int(agent.training_steps[k]),
                                                  m.assessor.best_min_return, member=k))
                if decision.train:
                    m.take_budget(cfg.updates_per_transition)  # 0 updates: the burst has just spent the pending ones
        if post_checkpoint.any():
            agent.save_checkpoint(post_checkpoint)

        for m, (next_obs, _, _, _, info, _, done_ids) in zip(members, steps):
            m.advance(next_obs, info, done_ids)
        stop = False
        if callback is not None:
            for e in (e for member_events in events for e in member_events):
                stop = bool(callback(e)) or stop
        return stop

    def _episode_end(self, k: int, i: int, truncated: np.ndarray, info: dict[str, Any]) -> EpisodeEnd:
        m = self.members[k]
        m.episodes += 1
        final_info = _env_info(info["final_info"], i) if "final_info" in info else {}
        return EpisodeEnd(self.env_steps, i, int(m.groups[i]), float(m.ep_return[i]), int(m.ep_length[i]),
                          bool(truncated[i]), final_info, member=k)

    def _burst(self, n_updates: np.ndarray) -> list[Trained | None]:
        """``max(n_updates)`` batched updates, member k active in the first ``n_updates[k]``."""
        agent = self.agent
        last = self._last_metrics
        for u in range(int(n_updates.max(initial=0))):
            active = n_updates > u
            for k in np.flatnonzero(active):
                self.members[k].assessor.before_update(int(agent.training_steps[k]))
            metrics = agent.train_step(None if active.all() else active)
            mask = torch.as_tensor(active, device=agent.device)
            for name, value in metrics.items():
                valid = mask & ~value.isnan()
                last[name] = value if name not in last else torch.where(valid, value, last[name])
        return [Trained(self.env_steps, int(agent.training_steps[k]), int(n),
                        {name: v[k] for name, v in last.items()}, member=k) if n else None
                for k, n in enumerate(n_updates)]

    # --- state ------------------------------------------------------------------------------------
    def state_dict(self, include_env: bool = True) -> dict[str, Any]:
        """Agent + every member's loop state; with ``include_env`` the members' envs are pickled."""
        return {"agent": self.agent.state_dict(), "members": [m.state_dict(include_env) for m in self.members],
                "seeds": list(self.seeds), "env_steps": self.env_steps, "vector_steps": self.vector_steps,
                "last_metrics": {k: v.cpu() for k, v in self._last_metrics.items()}}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict()``; a state of another seed list raises ValueError naming both."""
        if list(state["seeds"]) != self.seeds:
            raise ValueError(f"trainer state was saved with seeds {list(state['seeds'])}, this run {self.seeds}")
        self.agent.load_state_dict(state["agent"])
        for m, s in zip(self.members, state["members"]):
            m.load_state_dict(s)
        self.env_steps, self.vector_steps = int(state["env_steps"]), int(state["vector_steps"])
        self._last_metrics = {k: v.to(self.agent.device) for k, v in state["last_metrics"].items()}
