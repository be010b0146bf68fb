"""A compact reference TD7: one agent, plain torch, laid out as the original implementation is.

TD7 (Fujimoto et al. 2023, "For SALE") in the shape of its authors' three files: the helpers
(AvgL1Norm, LAP's Huber loss), the LAP buffer, and the networks with the agent (two separate
critic heads of ``nn.Linear`` layers, ``torch.optim.Adam``, a numpy buffer whose sampled rows are
copied into tensors on every update). It carries the project's changes to TD7 as plain code: one
LAP sub-buffer per movement group with its own write pointer, noise decay over the budget, Adam
weight decay and ``updates_per_transition``. Hyper-parameters come from a ``TD7Config`` (any object
with its fields).

It is the oracle of tests/agent (``pipeline.agent.TD7``'s members must update as this agent
does, given the same initial weights and generator) and the baseline of bench.agent and
bench.training (K of these updated in turn against one ``TD7`` of K members). Its only random
source after initialisation is ``self.rng`` (a ``torch.Generator`` seeded with ``seed``): per update
the replay's uniforms, then the target policy noise, as the project's agent draws them.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


# --- helpers ----------------------------------------------------------------------------------------
def avg_l1_norm(x: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    return x / x.abs().mean(-1, keepdim=True).clamp(min=eps)


def lap_huber(x: torch.Tensor, min_priority: float = 1.0) -> torch.Tensor:
    return torch.where(x < min_priority, 0.5 * x.pow(2), min_priority * x).sum(1).mean()


# --- LAP buffer -------------------------------------------------------------------------------------
class LAP:
    """Prioritised replay, one ring buffer per group; ``batch_per_group`` rows from every group
    (an empty group draws from a filled one)."""

    def __init__(self, obs_dim, action_dim, n_groups, capacity, batch_per_group, rng, alpha=0.4, min_priority=1.0,
                 device="cpu"):
        self.n_groups, self.capacity, self.batch_per_group = n_groups, capacity, batch_per_group
        self.rng, self.alpha, self.min_priority, self.device = rng, alpha, min_priority, device
        self.state = np.zeros((n_groups, capacity, obs_dim), np.float32)
        self.action = np.zeros((n_groups, capacity, action_dim), np.float32)
        self.next_state = np.zeros((n_groups, capacity, obs_dim), np.float32)
        self.reward = np.zeros((n_groups, capacity, 1), np.float32)
        self.not_done = np.zeros((n_groups, capacity, 1), np.float32)
        self.priority = torch.zeros(n_groups, capacity, device=device)
        self.max_priority = [1.0] * n_groups
        self.ptr = [0] * n_groups
        self.size = [0] * n_groups

    def add(self, group, state, action, next_state, reward, done):
        g, i = int(group), self.ptr[int(group)]
        self.state[g, i], self.action[g, i], self.next_state[g, i] = state, action, next_state
        self.reward[g, i], self.not_done[g, i] = reward, 1.0 - done
        self.priority[g, i] = self.max_priority[g]
        self.ptr[g] = (i + 1) % self.capacity
        self.size[g] = min(self.size[g] + 1, self.capacity)

    def sample(self):
        filled = [g for g in range(self.n_groups) if self.size[g]]
        u = torch.rand(self.n_groups, self.batch_per_group, device=self.device, generator=self.rng)
        groups, rows = [], []
        for g in range(self.n_groups):
            src = g if self.size[g] else filled[g % len(filled)]
            csum = torch.cumsum(self.priority[src, : self.size[src]], 0)
            ind = torch.searchsorted(csum, u[g] * csum[-1], right=True).clamp(max=self.size[src] - 1)
            groups.append(np.full(self.batch_per_group, src))
            rows.append(ind.cpu().numpy())
        self.group, self.ind = np.concatenate(groups), np.concatenate(rows)
        return tuple(torch.tensor(x[self.group, self.ind], device=self.device)
                     for x in (self.state, self.action, self.next_state, self.reward, self.not_done))

    def update_priority(self, priority):
        priority = priority.reshape(-1).detach()
        self.priority[self.group, self.ind] = priority
        for g in np.unique(self.group):
            self.max_priority[g] = max(float(priority[torch.as_tensor(self.group == g)].max()), self.max_priority[g])

    def reset_max_priority(self):
        for g in range(self.n_groups):
            top = float(self.priority[g, : self.size[g]].max()) if self.size[g] else 0.0
            self.max_priority[g] = max(top, self.min_priority**self.alpha)


# --- networks ---------------------------------------------------------------------------------------
class Actor(nn.Module):
    def __init__(self, obs_dim, action_dim, zs_dim=256, hdim=256):
        super().__init__()
        self.l0 = nn.Linear(obs_dim, hdim)
        self.l1 = nn.Linear(zs_dim + hdim, hdim)
        self.l2 = nn.Linear(hdim, hdim)
        self.l3 = nn.Linear(hdim, action_dim)

    def forward(self, state, zs):
        a = avg_l1_norm(self.l0(state))
        a = F.relu(self.l1(torch.cat([a, zs], 1)))
        a = F.relu(self.l2(a))
        return torch.tanh(self.l3(a))


class Encoder(nn.Module):
    def __init__(self, obs_dim, action_dim, zs_dim=256, hdim=256):
        super().__init__()
        self.zs1 = nn.Linear(obs_dim, hdim)
        self.zs2 = nn.Linear(hdim, hdim)
        self.zs3 = nn.Linear(hdim, zs_dim)
        self.zsa1 = nn.Linear(zs_dim + action_dim, hdim)
        self.zsa2 = nn.Linear(hdim, hdim)
        self.zsa3 = nn.Linear(hdim, zs_dim)

    def zs(self, state):
        zs = F.elu(self.zs1(state))
        zs = F.elu(self.zs2(zs))
        return avg_l1_norm(self.zs3(zs))

    def zsa(self, zs, action):
        zsa = F.elu(self.zsa1(torch.cat([zs, action], 1)))
        zsa = F.elu(self.zsa2(zsa))
        return self.zsa3(zsa)


class Critic(nn.Module):
    """Two critics; head j: ``q{j}.0`` on [s, a], ``q{j}.1`` on [AvgL1Norm(·), zsa, zs], ``q{j}.2``, ``q{j}.3``."""

    def __init__(self, obs_dim, action_dim, zs_dim=256, hdim=256):
        super().__init__()
        def head():
            return nn.ModuleList([nn.Linear(obs_dim + action_dim, hdim), nn.Linear(2 * zs_dim + hdim, hdim),
                                  nn.Linear(hdim, hdim), nn.Linear(hdim, 1)])
        self.q1, self.q2 = head(), head()

    def forward(self, state, action, zsa, zs):
        sa, embeddings = torch.cat([state, action], 1), torch.cat([zsa, zs], 1)
        out = []
        for l0, l1, l2, l3 in (self.q1, self.q2):
            q = torch.cat([avg_l1_norm(l0(sa)), embeddings], 1)
            out.append(l3(F.elu(l2(F.elu(l1(q))))))
        return torch.cat(out, 1)


# --- agent ------------------------------------------------------------------------------------------
class ReferenceTD7:
    def __init__(self, obs_dim, action_dim, cfg, n_groups=1, seed=0, total_env_steps=None, device="cpu"):
        self.cfg, self.device, self.total_env_steps = cfg, device, total_env_steps
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.actor = Actor(obs_dim, action_dim, cfg.zs_dim, cfg.actor_hidden).to(device)
            self.critic = Critic(obs_dim, action_dim, cfg.zs_dim, cfg.critic_hidden).to(device)
            self.encoder = Encoder(obs_dim, action_dim, cfg.zs_dim, cfg.encoder_hidden).to(device)
        adam = dict(lr=cfg.lr, weight_decay=cfg.weight_decay)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), **adam)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), **adam)
        self.encoder_optimizer = torch.optim.Adam(self.encoder.parameters(), **adam)
        self.copy_networks()

        self.rng = torch.Generator(device).manual_seed(seed)
        if cfg.per_group_replay:
            self.replay_buffer = LAP(obs_dim, action_dim, n_groups, cfg.group_capacity, cfg.batch_per_group, self.rng,
                                     cfg.lap_alpha, cfg.lap_min_priority, device)
        else:
            self.replay_buffer = LAP(obs_dim, action_dim, 1, cfg.buffer_size, cfg.batch_size, self.rng,
                                     cfg.lap_alpha, cfg.lap_min_priority, device)
        self.training_steps = 0
        self.env_steps = 0

        # checkpointing tracked values
        self.eps_since_update = 0
        self.updates_due = 0.0
        self.max_eps_before_update = cfg.max_eps_early
        self.min_return = 1e8
        self.best_min_return = -1e8

        # value clipping tracked values
        self.max, self.min = -1e8, 1e8
        self.max_target, self.min_target = 0.0, 0.0

    def copy_networks(self):
        """Targets, fixed encoders and checkpoint copies := the online networks (as at the start)."""
        self.actor_target, self.checkpoint_actor = copy.deepcopy(self.actor), copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        self.fixed_encoder, self.fixed_encoder_target = copy.deepcopy(self.encoder), copy.deepcopy(self.encoder)
        self.checkpoint_encoder = copy.deepcopy(self.encoder)

    def noise_scale(self):
        return 1.0 - min(self.env_steps / self.total_env_steps, 1.0) if self.cfg.noise_decay else 1.0

    def add(self, group, state, action, next_state, reward, done):
        self.replay_buffer.add(group, state, action, next_state, reward, done)
        self.env_steps += 1

    def select_action(self, state, use_checkpoint=False, noise=None):
        """Actions in [-1, 1] for states ``[N, obs_dim]``; ``noise`` (unit variance) scaled by the exploration std."""
        with torch.no_grad():
            state = torch.tensor(np.asarray(state), dtype=torch.float, device=self.device)
            encoder, actor = ((self.checkpoint_encoder, self.checkpoint_actor) if use_checkpoint
                              else (self.fixed_encoder, self.actor))
            action = actor(state, encoder.zs(state)).cpu().numpy()
        if noise is not None:
            action = action + noise * self.cfg.exploration_noise * self.noise_scale()
        return np.clip(action, -1.0, 1.0)

    def train(self):
        cfg = self.cfg
        self.training_steps += 1
        state, action, next_state, reward, not_done = self.replay_buffer.sample()

        # encoder
        with torch.no_grad():
            next_zs = self.encoder.zs(next_state)
        encoder_loss = F.mse_loss(self.encoder.zsa(self.encoder.zs(state), action), next_zs)
        self.encoder_optimizer.zero_grad()
        encoder_loss.backward()
        self.encoder_optimizer.step()

        # critic
        with torch.no_grad():
            fixed_target_zs = self.fixed_encoder_target.zs(next_state)
            sigma = cfg.target_policy_noise * self.noise_scale()
            noise = (torch.randn(action.shape, device=self.device, generator=self.rng) * sigma).clamp(
                -cfg.target_noise_clip, cfg.target_noise_clip)
            next_action = (self.actor_target(next_state, fixed_target_zs) + noise).clamp(-1, 1)
            fixed_target_zsa = self.fixed_encoder_target.zsa(fixed_target_zs, next_action)
            q_target = self.critic_target(next_state, next_action, fixed_target_zsa, fixed_target_zs).min(1, keepdim=True)[0]
            q_target = reward + not_done * cfg.discount * q_target.clamp(self.min_target, self.max_target)
            self.max = max(self.max, float(q_target.max()))
            self.min = min(self.min, float(q_target.min()))
            fixed_zs = self.fixed_encoder.zs(state)
            fixed_zsa = self.fixed_encoder.zsa(fixed_zs, action)
        td = (self.critic(state, action, fixed_zsa, fixed_zs) - q_target).abs()
        critic_loss = lap_huber(td, cfg.lap_min_priority)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()

        # LAP
        self.replay_buffer.update_priority(td.max(1)[0].clamp(min=cfg.lap_min_priority).pow(cfg.lap_alpha))
        losses = {"encoder_loss": float(encoder_loss.detach()), "critic_loss": float(critic_loss.detach())}

        # actor
        if self.training_steps % cfg.policy_update_interval == 0:
            actor = self.actor(state, fixed_zs)
            actor_loss = -self.critic(state, actor, self.fixed_encoder.zsa(fixed_zs, actor), fixed_zs).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            losses["actor_loss"] = float(actor_loss.detach())

        # targets
        if self.training_steps % cfg.target_update_interval == 0:
            self.actor_target.load_state_dict(self.actor.state_dict())
            self.critic_target.load_state_dict(self.critic.state_dict())
            self.fixed_encoder_target.load_state_dict(self.fixed_encoder.state_dict())
            self.fixed_encoder.load_state_dict(self.encoder.state_dict())
            self.replay_buffer.reset_max_priority()
            self.max_target, self.min_target = self.max, self.min
        return losses

    # checkpoints: call at each episode end with the transitions collected since the previous call
    # (with one environment, the episode's length)
    def maybe_train_and_checkpoint(self, ep_timesteps, ep_return):
        self.eps_since_update += 1
        self.updates_due += ep_timesteps * self.cfg.updates_per_transition
        self.min_return = min(self.min_return, ep_return)
        if self.min_return < self.best_min_return:  # worse than the checkpoint: end the assessment early
            self.train_and_reset()
        elif self.eps_since_update == self.max_eps_before_update:
            self.best_min_return = self.min_return
            self.checkpoint_actor.load_state_dict(self.actor.state_dict())
            self.checkpoint_encoder.load_state_dict(self.fixed_encoder.state_dict())
            self.train_and_reset()

    def train_and_reset(self):
        n = int(self.updates_due)
        for _ in range(n):
            if self.training_steps == self.cfg.steps_before_checkpointing:
                self.best_min_return *= self.cfg.checkpoint_reset_weight
                self.max_eps_before_update = self.cfg.max_eps_late
            self.train()
        self.updates_due -= n
        self.eps_since_update = 0
        self.min_return = 1e8
