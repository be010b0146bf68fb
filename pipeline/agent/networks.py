"""TD7 networks (Fujimoto et al. 2023): SALE encoder, twin critic, deterministic actor.

Shapes: ``obs [B, obs_dim]``, ``action [B, action_dim]`` in [-1, 1], embeddings ``zs, zsa [B, zs_dim]``.
The twin critic keeps both heads' weights stacked (``[2, in, out]``) and evaluates them with one
batched matmul per layer; it computes exactly the two critics of the paper, initialised like
``nn.Linear`` (uniform ±1/√fan_in).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def avg_l1_norm(x: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """AvgL1Norm: ``x / max(mean(|x|), eps)`` over the last dimension (the mean |x| becomes 1)."""
    return x / x.abs().mean(dim=-1, keepdim=True).clamp_min(eps)


class Encoder(nn.Module):
    """SALE: ``zs = AvgL1Norm(f(s))`` and ``zsa = g(zs, a)`` (ELU MLPs, 3 layers each)."""

    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int = 256, hidden: int = 256):
        super().__init__()
        self.zs1 = nn.Linear(obs_dim, hidden)
        self.zs2 = nn.Linear(hidden, hidden)
        self.zs3 = nn.Linear(hidden, zs_dim)
        self.zsa1 = nn.Linear(zs_dim + action_dim, hidden)
        self.zsa2 = nn.Linear(hidden, hidden)
        self.zsa3 = nn.Linear(hidden, zs_dim)

    def zs(self, obs: torch.Tensor) -> torch.Tensor:
        h = F.elu(self.zs1(obs))
        h = F.elu(self.zs2(h))
        return avg_l1_norm(self.zs3(h))

    def zsa(self, zs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        h = F.elu(self.zsa1(torch.cat([zs, action], dim=-1)))
        h = F.elu(self.zsa2(h))
        return self.zsa3(h)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The state embedding zs (what the exported controller needs)."""
        return self.zs(obs)


class Actor(nn.Module):
    """``a = tanh(MLP([AvgL1Norm(W0 s), zs]))`` with ReLU hidden layers; a in [-1, 1]."""

    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int = 256, hidden: int = 256):
        super().__init__()
        self.l0 = nn.Linear(obs_dim, hidden)
        self.l1 = nn.Linear(zs_dim + hidden, hidden)
        self.l2 = nn.Linear(hidden, hidden)
        self.l3 = nn.Linear(hidden, action_dim)

    def forward(self, obs: torch.Tensor, zs: torch.Tensor) -> torch.Tensor:
        h = avg_l1_norm(self.l0(obs))
        h = F.relu(self.l1(torch.cat([h, zs], dim=-1)))
        h = F.relu(self.l2(h))
        return torch.tanh(self.l3(h))


def _uniform_(t: torch.Tensor, fan_in: int) -> torch.Tensor:
    bound = 1.0 / math.sqrt(fan_in)
    with torch.no_grad():
        return t.uniform_(-bound, bound)


class TwinCritic(nn.Module):
    """Two critics ``Q_i(s, a, zsa, zs)``, ELU, returned side by side as ``[B, 2]``.

    Each head: ``h0 = AvgL1Norm(W0 [s, a])``, ``h1 = elu(W1 [h0, zsa, zs])``, ``h2 = elu(W2 h1)``,
    ``Q = W3 h2``. Both heads' layers are stacked on a leading axis of size 2; the shared input
    ``[zsa, zs]`` of layer 1 goes through one matmul for both heads.
    """

    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int = 256, hidden: int = 256):
        super().__init__()
        sa_dim, h = obs_dim + action_dim, hidden
        fan1 = h + 2 * zs_dim
        # layer 0 of both heads side by side: [s, a] -> [h | h]
        self.w0 = nn.Parameter(_uniform_(torch.empty(sa_dim, 2 * h), sa_dim))
        self.b0 = nn.Parameter(_uniform_(torch.empty(2 * h), sa_dim))
        # layer 1 split into the per-head part (acting on h0) and the shared embedding part
        self.w1h = nn.Parameter(_uniform_(torch.empty(2, h, h), fan1))
        self.w1e = nn.Parameter(_uniform_(torch.empty(2 * zs_dim, 2 * h), fan1))
        self.b1 = nn.Parameter(_uniform_(torch.empty(2 * h), fan1))
        self.w2 = nn.Parameter(_uniform_(torch.empty(2, h, h), h))
        self.b2 = nn.Parameter(_uniform_(torch.empty(2, 1, h), h))
        self.w3 = nn.Parameter(_uniform_(torch.empty(2, h, 1), h))
        self.b3 = nn.Parameter(_uniform_(torch.empty(2, 1, 1), h))
        self.hidden = h

    def forward(self, obs: torch.Tensor, action: torch.Tensor, zsa: torch.Tensor, zs: torch.Tensor) -> torch.Tensor:
        h, batch = self.hidden, obs.shape[0]
        h0 = torch.addmm(self.b0, torch.cat([obs, action], dim=-1), self.w0)  # [B, 2h]
        h0 = avg_l1_norm(h0.view(batch, 2, h)).transpose(0, 1)  # [2, B, h]
        e = torch.addmm(self.b1, torch.cat([zsa, zs], dim=-1), self.w1e)  # [B, 2h]
        e = e.view(batch, 2, h).transpose(0, 1)  # [2, B, h]
        h1 = F.elu(torch.baddbmm(e, h0, self.w1h))
        h2 = F.elu(torch.baddbmm(self.b2, h1, self.w2))
        q = torch.baddbmm(self.b3, h2, self.w3)  # [2, B, 1]
        return q.squeeze(-1).transpose(0, 1)  # [B, 2]


class Policy(nn.Module):
    """Encoder + actor as one module: observation ``[B, obs_dim]`` in, action in [-1, 1] out."""

    def __init__(self, encoder: Encoder, actor: Actor):
        super().__init__()
        self.encoder = encoder
        self.actor = actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, self.encoder.zs(obs))
