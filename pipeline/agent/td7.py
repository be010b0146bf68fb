"""TD7 (Fujimoto et al. 2023): K independent agents, one per training seed, computed as one.

One update (``train_step``) of a member: the SALE encoder learns to predict ``zs(s')`` from
``zsa(zs(s), a)``; the twin critic regresses on ``r + γ·not_done·clip(min_i Q'_i(s', a'), range)``
with ``a' = clip(actor'(s') + clip(σ·noise, ±c), ±1)``, using LAP's Huber loss, and the replay
priorities become ``max(max_i |δ_i|, min_priority)^α``; every ``policy_update_interval`` updates the
actor ascends the mean of both critics; every ``target_update_interval`` updates the targets and
the fixed encoders are hard-copied, the clipping range takes the running range and each replay
group's max priority is recomputed. The actor and critic see the *fixed* encoder (the previous copy
of the encoder), the targets the one before that.

Member ``k`` has seed ``seeds[k]``: its own initial weights, replay (LAP priorities, groups, write
pointers), generator (replay draws, target policy noise), value clipping range, checkpoint policy,
optimiser moments and counters. What is shared is the computation: every network holds the K
members' parameters stacked (``stacked.Stacked``), so one update of all members is one pass of
batched matmuls and one fused Adam call per network. K = 1 is one agent.

``train_step(active)`` updates only the members where ``active`` is set (TD7's checkpoints make
members train at different times); the others are left exactly as they were. Each member's actor
and target updates follow its own update count. Masks are computed on the host from host counters
and sent to the device, so the hot path never waits for the device (no ``.item()``).

Arrays are ``[K, N, ...]``: observations ``float32 [K, N, obs_dim]``, actions ``[K, N, A]`` in
[-1, 1]. Network initialisation uses a forked, seeded global generator and leaves the global
state untouched.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from pipeline.agent import stacked
from pipeline.agent.config import TD7Config
from pipeline.agent.networks import Actor, Encoder, Policy, TwinCritic
from pipeline.agent.noise import LinearSchedule
from pipeline.agent.replay import LAPReplay


def lap_huber(td_abs: torch.Tensor, min_priority: float = 1.0) -> torch.Tensor:
    """LAP's loss on ``|δ|`` ``[..., B, 2]``: ½δ² below ``min_priority``, ``min_priority·|δ|`` above; Σ heads, mean rows."""
    return torch.where(td_abs < min_priority, 0.5 * td_abs.pow(2), min_priority * td_abs).sum(dim=-1).mean(dim=-1)


def noise_schedule(cfg: TD7Config, total_env_steps: int | None) -> LinearSchedule:
    """Factor of both noises over the transitions stored: 1 → 0 over the budget with ``noise_decay``
    (which then needs ``total_env_steps``), else constant 1."""
    if cfg.noise_decay and not total_env_steps:
        raise ValueError("noise_decay needs total_env_steps (the training budget in transitions)")
    return LinearSchedule(1.0, 0.0 if cfg.noise_decay else 1.0, total_env_steps or 0)


def _check_meta(mine: dict[str, Any], theirs: dict[str, Any]) -> None:
    """ValueError naming every entry (and config field) where a saved agent's ``meta`` differs from ``mine``."""
    if theirs.get("seeds") != mine["seeds"]:
        raise ValueError(f"agent state was saved with seeds {theirs.get('seeds')}, this run {mine['seeds']}")
    diff = sorted(k for k in mine if mine[k] != theirs.get(k))
    if diff:
        detail = {k: (theirs.get(k), mine[k]) for k in diff if k != "cfg"}
        if "cfg" in diff:
            cfg_t = theirs.get("cfg") or {}
            detail["cfg"] = {k: (cfg_t.get(k), v) for k, v in mine["cfg"].items() if cfg_t.get(k) != v}
        raise ValueError(f"agent state does not match this agent (saved, current): {detail}")


def _backward(loss: torch.Tensor, inputs: list[torch.Tensor] | None = None) -> None:
    # the gradients are views of one [K, P] buffer, not dense tensors: torch warns (once) that
    # this "may impair performance"; it does not here (the fused Adam step reads rows of the buffer)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="grad and param do not obey the gradient layout contract")
        loss.backward(inputs=inputs)


class TD7:
    """K TD7 agents (``k = len(seeds)``): networks, optimisers, LAP replay and counters, per member.

    Args:
        obs_dim, action_dim: sizes of one observation and one action.
        cfg: hyper-parameters (``agent:``; conf/agent/td7.yaml is the original TD7's).
        seeds: one per member: network initialisation, replay sampling and target policy noise.
        n_groups: movement groups (replay sub-buffers) when ``cfg.per_group_replay``; else 1 is used.
        device: torch device of networks and replay ("cpu", "cuda").
        total_env_steps: training budget in transitions per member; required with ``cfg.noise_decay``
            (both noises decay linearly to 0 over it).
    """

    _NETS = ("encoder", "fixed_encoder", "fixed_encoder_target", "critic", "critic_target", "actor",
             "actor_target", "checkpoint_encoder", "checkpoint_actor")
    _OPTS = ("encoder_opt", "critic_opt", "actor_opt")

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        cfg: TD7Config,
        seeds: Sequence[int] = (0,),
        n_groups: int = 1,
        device: str | torch.device = "cpu",
        total_env_steps: int | None = None,
    ):
        self.cfg = cfg
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("TD7 needs at least one seed")
        self.k = k = len(self.seeds)
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.n_groups = n_groups if cfg.per_group_replay else 1
        self.device = torch.device(device)
        self.total_env_steps = total_env_steps
        self.decay = noise_schedule(cfg, total_env_steps)

        encoders, critics, actors = [], [], []
        for seed in self.seeds:  # each member's initial weights, from its own seed
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(seed)
                encoders.append(Encoder(obs_dim, action_dim, cfg.zs_dim, cfg.encoder_hidden).to(self.device))
                critics.append(TwinCritic(obs_dim, action_dim, cfg.zs_dim, cfg.critic_hidden).to(self.device))
                actors.append(Actor(obs_dim, action_dim, cfg.zs_dim, cfg.actor_hidden).to(self.device))
        self.encoder, self.actor = stacked.Stacked(encoders, True), stacked.Stacked(actors, True)
        self.critic = stacked.Stacked(critics, True, per_head=stacked.CRITIC_HEADS)
        self.fixed_encoder, self.fixed_encoder_target, self.checkpoint_encoder = (
            stacked.Stacked(encoders, False) for _ in range(3))
        self.critic_target = stacked.Stacked(critics, False, per_head=stacked.CRITIC_HEADS)
        self.actor_target, self.checkpoint_actor = (stacked.Stacked(actors, False) for _ in range(2))
        adam = dict(lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.encoder_opt, self.critic_opt, self.actor_opt = (
            stacked.StackedAdam(net, **adam) for net in (self.encoder, self.critic, self.actor))

        self.generators = [torch.Generator(self.device) for _ in self.seeds]
        for g, seed in zip(self.generators, self.seeds):
            g.manual_seed(seed)
        per_group = cfg.per_group_replay
        self.replay = LAPReplay(
            obs_dim, action_dim, self.n_groups,
            capacity=cfg.group_capacity if per_group else cfg.buffer_size,
            batch_per_group=cfg.batch_per_group if per_group else cfg.batch_size,
            generators=self.generators, alpha=cfg.lap_alpha, min_priority=cfg.lap_min_priority, device=self.device,
            teacher=cfg.bc_weight > 0,
        )
        self.bc = LinearSchedule(cfg.bc_weight, cfg.bc_weight * (cfg.bc_floor if cfg.bc_anneal_steps else 1.0),
                                 cfg.bc_anneal_steps)
        self.training_steps = np.zeros(k, dtype=np.int64)  # gradient updates done, per member
        self.env_steps = np.zeros(k, dtype=np.int64)  # transitions stored, per member
        f32 = dict(dtype=torch.float32, device=self.device)
        # running range of the critic targets, and the range they are clipped to (TD7: starts at 0)
        self.value_max = torch.full((k,), -1e8, **f32)
        self.value_min = torch.full((k,), 1e8, **f32)
        self.target_max = torch.zeros(k, **f32)
        self.target_min = torch.zeros(k, **f32)
        self._nan = torch.full((k,), float("nan"), **f32)

    # --- acting -----------------------------------------------------------------------------------
    @property
    def noise_scale(self) -> np.ndarray:
        """Per member: decay factor of both noises (1 → 0 over the budget with noise_decay, else 1)."""
        return np.array([self.decay(int(s)) for s in self.env_steps])

    @property
    def bc_lambda(self) -> np.ndarray:
        """Per member: the weight λ of the behaviour-cloning term at its transitions stored."""
        return np.array([self.bc(int(s)) for s in self.env_steps])

    @property
    def exploration_std(self) -> np.ndarray:
        """Per member: std of the exploration noise now (action units)."""
        return self.cfg.exploration_noise * self.noise_scale

    def _policy(self, use_checkpoint: bool) -> tuple[stacked.Stacked, stacked.Stacked]:
        if use_checkpoint and self.cfg.use_checkpoints:
            return self.checkpoint_encoder, self.checkpoint_actor
        return self.fixed_encoder, self.actor

    @torch.no_grad()
    def act(self, obs: np.ndarray, explore_noise: np.ndarray | None = None, use_checkpoint: bool = False) -> np.ndarray:
        """Actions ``[K, N, A]`` in [-1, 1] for ``obs [K, N, obs_dim]``.

        ``explore_noise`` (already scaled, action units) is added before clipping. With
        ``use_checkpoint`` (evaluation, export) the checkpoint policy acts, when checkpoints are on.
        """
        obs_t = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        encoder, actor = self._policy(use_checkpoint)
        action = stacked.actor(actor, obs_t, stacked.encoder_zs(encoder, obs_t)).cpu().numpy().astype(np.float64)
        if explore_noise is not None:
            action = action + explore_noise
        return np.clip(action, -1.0, 1.0)

    def store(self, group, obs, action, reward, next_obs, terminated, teacher=None) -> None:
        """Add N transitions per member (``group`` int [K, N]); ``terminated`` only, not truncated;
        ``teacher`` [K, N, A]: a teacher's actions at ``obs`` (needed with ``cfg.bc_weight > 0``)."""
        self.replay.add(group, obs, action, reward, next_obs, terminated, teacher)
        self.env_steps += np.asarray(group).reshape(self.k, -1).shape[1]

    # --- learning ---------------------------------------------------------------------------------
    def train_step(self, active: np.ndarray | None = None) -> dict[str, torch.Tensor]:
        """One TD7 update of the members where ``active`` (bool [K], host) is set; all when None.

        Returns detached ``[K]`` tensors (call ``float()`` only when logging); an inactive member's
        entries, and ``actor_loss`` of a member that did no actor update, are NaN.
        """
        cfg, k, dev = self.cfg, self.k, self.device
        on = np.ones(k, dtype=bool) if active is None else np.asarray(active, dtype=bool).reshape(k)
        if not on.any():
            return {name: self._nan for name in ("encoder_loss", "critic_loss", "actor_loss")}
        mask = None if on.all() else torch.as_tensor(on, device=dev)
        self.training_steps += on
        b = self.replay.sample(on)

        # SALE encoder: zsa(zs(s), a) predicts zs(s')
        with torch.no_grad():
            next_zs = stacked.encoder_zs(self.encoder, b.next_obs)
        pred_zs = stacked.encoder_zsa(self.encoder, stacked.encoder_zs(self.encoder, b.obs), b.action)
        encoder_loss = (pred_zs - next_zs).pow(2).mean(dim=(1, 2))  # [K]
        self.encoder_opt.zero_grad()
        _backward(encoder_loss.sum())
        self.encoder_opt.step(on)

        # critic target with policy smoothing, clipped to each member's last window's value range
        with torch.no_grad():
            sigma = torch.as_tensor(cfg.target_policy_noise * self.noise_scale, dtype=torch.float32, device=dev)
            noise = torch.stack([torch.randn(b.action.shape[1:], device=dev, generator=g) if on[m]
                                 else torch.zeros(b.action.shape[1:], device=dev) for m, g in enumerate(self.generators)])
            noise = (noise * sigma.view(k, 1, 1)).clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
            target_zs = stacked.encoder_zs(self.fixed_encoder_target, b.next_obs)
            next_action = (stacked.actor(self.actor_target, b.next_obs, target_zs) + noise).clamp(-1.0, 1.0)
            target_zsa = stacked.encoder_zsa(self.fixed_encoder_target, target_zs, next_action)
            q_next = stacked.critic(self.critic_target, b.next_obs, next_action, target_zsa, target_zs)
            q_next = q_next.min(dim=-1, keepdim=True).values.clamp(self.target_min.view(k, 1, 1), self.target_max.view(k, 1, 1))
            q_target = b.reward + b.not_done * cfg.discount * q_next
            value_max = torch.maximum(self.value_max, q_target.amax(dim=(1, 2)))
            value_min = torch.minimum(self.value_min, q_target.amin(dim=(1, 2)))
            self.value_max = value_max if mask is None else torch.where(mask, value_max, self.value_max)
            self.value_min = value_min if mask is None else torch.where(mask, value_min, self.value_min)
            fixed_zs = stacked.encoder_zs(self.fixed_encoder, b.obs)
            fixed_zsa = stacked.encoder_zsa(self.fixed_encoder, fixed_zs, b.action)

        q = stacked.critic(self.critic, b.obs, b.action, fixed_zsa, fixed_zs)
        td_abs = (q - q_target).abs()
        critic_loss = lap_huber(td_abs, cfg.lap_min_priority)  # [K]
        self.critic_opt.zero_grad()
        _backward(critic_loss.sum())
        self.critic_opt.step(on)
        with torch.no_grad():
            priority = td_abs.amax(dim=-1).clamp_min(cfg.lap_min_priority).pow(cfg.lap_alpha)
        self.replay.update_priority(priority, mask)
        metrics = {"encoder_loss": encoder_loss.detach(), "critic_loss": critic_loss.detach()}
        if mask is not None:
            metrics = {n: torch.where(mask, v, self._nan) for n, v in metrics.items()}

        policy = on & (self.training_steps % cfg.policy_update_interval == 0)
        metrics["actor_loss"] = self._nan
        if self.replay.teacher is not None:
            metrics["bc_loss"] = self._nan
        if policy.any():
            action = stacked.actor(self.actor, b.obs, fixed_zs)
            q_pi = stacked.critic(self.critic, b.obs, action, stacked.encoder_zsa(self.fixed_encoder, fixed_zs, action), fixed_zs)
            actor_loss = -q_pi.mean(dim=(1, 2))
            if b.teacher is not None:  # behaviour cloning: λ·mean (π(s) − a_teacher)², λ per member
                bc_loss = (action - b.teacher).pow(2).mean(dim=(1, 2))
                actor_loss = actor_loss + torch.as_tensor(self.bc_lambda, dtype=torch.float32, device=dev) * bc_loss
                metrics["bc_loss"] = bc_loss.detach() if policy.all() else torch.where(
                    torch.as_tensor(policy, device=dev), bc_loss.detach(), self._nan)
            self.actor_opt.zero_grad()
            _backward(actor_loss.sum(), inputs=self.actor.tensors())  # no gradients for the critic's weights
            self.actor_opt.step(policy)
            metrics["actor_loss"] = actor_loss.detach() if policy.all() else torch.where(
                torch.as_tensor(policy, device=dev), actor_loss.detach(), self._nan)

        targets = on & (self.training_steps % cfg.target_update_interval == 0)
        if targets.any():
            self.update_targets(targets)
        return metrics

    def update_targets(self, members: np.ndarray | None = None) -> None:
        """Hard copies (targets ← online, fixed-target encoder ← fixed ← online), clip range and max
        priority, for the members where ``members`` (bool [K], host) is set; all when None."""
        mask = None if members is None or members.all() else torch.as_tensor(members, device=self.device)
        self.actor_target.copy_(self.actor, mask)
        self.critic_target.copy_(self.critic, mask)
        self.fixed_encoder_target.copy_(self.fixed_encoder, mask)
        self.fixed_encoder.copy_(self.encoder, mask)
        self.replay.reset_max_priority(mask)
        self.target_max = self.value_max.clone() if mask is None else torch.where(mask, self.value_max, self.target_max)
        self.target_min = self.value_min.clone() if mask is None else torch.where(mask, self.value_min, self.target_min)

    def save_checkpoint(self, members: np.ndarray | None = None) -> None:
        """The current policy (actor and the fixed encoder it acts with) of the members where
        ``members`` (bool [K]) is set becomes their checkpoint; all when None."""
        members = np.ones(self.k, dtype=bool) if members is None else np.asarray(members, dtype=bool).reshape(self.k)
        mask = None if members.all() else torch.as_tensor(members, device=self.device)
        self.checkpoint_actor.copy_(self.actor, mask)
        self.checkpoint_encoder.copy_(self.fixed_encoder, mask)

    # --- export -----------------------------------------------------------------------------------
    def export_modules(self, k: int, use_checkpoint: bool = True) -> dict[str, torch.nn.Module]:
        """Member ``k``'s acting encoder and actor as plain CPU modules in eval mode, and both as one ``policy``.

        ``policy(obs [B, obs_dim]) -> action [B, action_dim]`` in [-1, 1]; all three are
        TorchScript-able (``torch.jit.script``). ``encoder(obs)`` gives zs, ``actor(obs, zs)`` actions.
        """
        stacked_encoder, stacked_actor = self._policy(use_checkpoint)
        cfg = self.cfg
        encoder = Encoder(self.obs_dim, self.action_dim, cfg.zs_dim, cfg.encoder_hidden)
        actor = Actor(self.obs_dim, self.action_dim, cfg.zs_dim, cfg.actor_hidden)
        encoder.load_state_dict(stacked_encoder.member(k))
        actor.load_state_dict(stacked_actor.member(k))
        encoder, actor = encoder.cpu().eval().requires_grad_(False), actor.cpu().eval().requires_grad_(False)
        return {"encoder": encoder, "actor": actor, "policy": Policy(encoder, actor).eval()}

    # --- state ------------------------------------------------------------------------------------
    def _meta(self) -> dict[str, Any]:
        return {"seeds": list(self.seeds), "obs_dim": self.obs_dim, "action_dim": self.action_dim,
                "n_groups": self.n_groups, "cfg": dataclasses.asdict(self.cfg), "total_env_steps": self.total_env_steps}

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-for-bit: networks, optimisers, replay, RNG, counters;
        ``meta`` holds the seeds and the configuration."""
        return {
            "meta": self._meta(),
            "nets": {n: getattr(self, n).state_dict() for n in self._NETS},
            "opts": {n: getattr(self, n).state_dict() for n in self._OPTS},
            "replay": self.replay.state_dict(),
            "generators": [g.get_state() for g in self.generators],
            "training_steps": self.training_steps.copy(),
            "env_steps": self.env_steps.copy(),
            "values": torch.stack([self.value_max, self.value_min, self.target_max, self.target_min]).cpu(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict()``; another seed list or configuration raises ValueError naming it."""
        _check_meta(self._meta(), state.get("meta", {}))
        for n in self._NETS:
            getattr(self, n).load_state_dict(state["nets"][n])
        for n in self._OPTS:
            getattr(self, n).load_state_dict(state["opts"][n])
        self.replay.load_state_dict(state["replay"])
        for g, s in zip(self.generators, state["generators"]):
            g.set_state(s.cpu())  # a CPU ByteTensor for any device
        self.training_steps = np.asarray(state["training_steps"], dtype=np.int64).copy()
        self.env_steps = np.asarray(state["env_steps"], dtype=np.int64).copy()
        v = state["values"].to(self.device)
        self.value_max, self.value_min, self.target_max, self.target_min = (x.clone() for x in v)
