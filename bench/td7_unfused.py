"""Baseline for bench.agent: one TD7 update laid out as the original implementation does it.

Same computation as ``pipeline.agent.TD7.train_step`` (same losses, targets, priorities), in the
original's layout: two separate critic networks, fixed/target copies that still track gradients,
the actor loss back-propagated into every network, for-loop Adam, and a numpy replay whose
sampled rows are copied into tensors on every update. Timed side by side with the project's
agent (interleaved), it gives the speed-up on a shared machine where absolute figures drift.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pipeline.agent.networks import Actor, Encoder, avg_l1_norm


class _Critic(nn.Module):
    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int, hidden: int):
        super().__init__()
        self.heads = nn.ModuleList(
            nn.ModuleList([nn.Linear(obs_dim + action_dim, hidden), nn.Linear(2 * zs_dim + hidden, hidden),
                           nn.Linear(hidden, hidden), nn.Linear(hidden, 1)]) for _ in range(2))

    def forward(self, obs, action, zsa, zs):
        sa, emb = torch.cat([obs, action], 1), torch.cat([zsa, zs], 1)
        out = []
        for l0, l1, l2, l3 in self.heads:
            q = torch.cat([avg_l1_norm(l0(sa)), emb], 1)
            out.append(l3(F.elu(l2(F.elu(l1(q))))))
        return torch.cat(out, 1)


class UnfusedTD7:
    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int = 256, hidden: int = 256, batch: int = 256,
                 capacity: int = 1_000_000, seed: int = 0):
        torch.manual_seed(seed)
        self.encoder = Encoder(obs_dim, action_dim, zs_dim, hidden)
        self.critic = _Critic(obs_dim, action_dim, zs_dim, hidden)
        self.actor = Actor(obs_dim, action_dim, zs_dim, hidden)
        self.fixed_encoder, self.fixed_encoder_target = copy.deepcopy(self.encoder), copy.deepcopy(self.encoder)
        self.critic_target, self.actor_target = copy.deepcopy(self.critic), copy.deepcopy(self.actor)
        self.opts = [torch.optim.Adam(m.parameters(), lr=3e-4) for m in (self.encoder, self.critic, self.actor)]
        self.batch, self.steps = batch, 0
        self.max, self.min, self.max_target, self.min_target = -1e8, 1e8, 0.0, 0.0
        self.max_priority = 1.0
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros((capacity, action_dim), np.float32)
        self.reward = np.zeros((capacity, 1), np.float32)
        self.not_done = np.zeros((capacity, 1), np.float32)
        self.priority = torch.zeros(capacity)
        self.size = 0

    def fill(self, obs, action, reward, next_obs, terminated) -> None:
        n = len(obs)
        self.obs[:n], self.action[:n], self.next_obs[:n] = obs, action, next_obs
        self.reward[:n, 0], self.not_done[:n, 0] = reward, 1.0 - terminated
        self.priority[:n] = 1.0
        self.size = n

    def train_step(self) -> None:
        self.steps += 1
        csum = torch.cumsum(self.priority[: self.size], 0)
        ind = torch.searchsorted(csum, torch.rand(self.batch) * csum[-1]).cpu().numpy()
        s, a, ns = (torch.tensor(x[ind]) for x in (self.obs, self.action, self.next_obs))
        r, nd = torch.tensor(self.reward[ind]), torch.tensor(self.not_done[ind])
        enc_opt, critic_opt, actor_opt = self.opts

        with torch.no_grad():
            next_zs = self.encoder.zs(ns)
        enc_loss = F.mse_loss(self.encoder.zsa(self.encoder.zs(s), a), next_zs)
        enc_opt.zero_grad()
        enc_loss.backward()
        enc_opt.step()

        with torch.no_grad():
            tzs = self.fixed_encoder_target.zs(ns)
            noise = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
            na = (self.actor_target(ns, tzs) + noise).clamp(-1, 1)
            tzsa = self.fixed_encoder_target.zsa(tzs, na)
            qt = self.critic_target(ns, na, tzsa, tzs).min(1, keepdim=True)[0]
            qt = r + nd * 0.99 * qt.clamp(self.min_target, self.max_target)
            self.max, self.min = max(self.max, float(qt.max())), min(self.min, float(qt.min()))
            fzs = self.fixed_encoder.zs(s)
            fzsa = self.fixed_encoder.zsa(fzs, a)
        td = (self.critic(s, a, fzsa, fzs) - qt).abs()
        critic_loss = torch.where(td < 1.0, 0.5 * td.pow(2), td).sum(1).mean()
        critic_opt.zero_grad()
        critic_loss.backward()
        critic_opt.step()
        priority = td.max(1)[0].clamp(min=1.0).pow(0.4)
        self.priority[ind] = priority.detach()
        self.max_priority = max(float(priority.detach().max()), self.max_priority)

        if self.steps % 2 == 0:
            pi = self.actor(s, fzs)
            actor_loss = -self.critic(s, pi, self.fixed_encoder.zsa(fzs, pi), fzs).mean()
            actor_opt.zero_grad()
            actor_loss.backward()
            actor_opt.step()

        if self.steps % 250 == 0:
            self.actor_target.load_state_dict(self.actor.state_dict())
            self.critic_target.load_state_dict(self.critic.state_dict())
            self.fixed_encoder_target.load_state_dict(self.fixed_encoder.state_dict())
            self.fixed_encoder.load_state_dict(self.encoder.state_dict())
            self.max_priority = float(self.priority[: self.size].max())
            self.max_target, self.min_target = self.max, self.min
