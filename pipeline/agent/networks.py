"""One member's TD7 networks (Fujimoto et al. 2023) as torch modules: SALE encoder, twin critic, actor.

They give a member its initial weights (``td7.TD7`` stacks K of them, ``stacked``, and trains them
with the stacked forwards) and the exported policy (``TD7.export_modules``: ``Encoder``, ``Actor``
and both as ``Policy``, TorchScript-able). Shapes: ``obs [B, obs_dim]``, ``action [B, action_dim]``
in [-1, 1], embeddings ``zs, zsa [B, zs_dim]``. Every layer is initialised like ``nn.Linear``
(uniform ±1/√fan_in).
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
    """SALE: ``zs = AvgL1Norm(f(s))`` and ``zsa = g(zs, a)`` (ELU MLPs, 3 layers each).

    The exported policy needs ``zs`` only; ``zsa`` is computed in training, for K members at once
    (``stacked.encoder_zsa``).
    """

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
    """The parameters of two critics ``Q_i(s, a, zsa, zs)`` (ELU), both heads' layers stacked.

    Each head: ``h0 = AvgL1Norm(W0 [s, a])``, ``h1 = elu(W1 [h0, zsa, zs])``, ``h2 = elu(W2 h1)``,
    ``Q = W3 h2``. Layer 0 of both heads lies side by side (``w0 [sa, 2h]``), layer 1 is split into
    the per-head part acting on h0 (``w1h [2, h, h]``) and the part acting on the shared ``[zsa, zs]``
    (``w1e [2·zs, 2h]``), and layers 2 and 3 are stacked on a leading head axis. The critic is only
    ever evaluated for K members at once: its forward is ``stacked.critic``.
    """

    def __init__(self, obs_dim: int, action_dim: int, zs_dim: int = 256, hidden: int = 256):
        super().__init__()
        sa_dim, h = obs_dim + action_dim, hidden
        fan1 = h + 2 * zs_dim
        self.w0 = nn.Parameter(_uniform_(torch.empty(sa_dim, 2 * h), sa_dim))
        self.b0 = nn.Parameter(_uniform_(torch.empty(2 * h), sa_dim))
        self.w1h = nn.Parameter(_uniform_(torch.empty(2, h, h), fan1))
        self.w1e = nn.Parameter(_uniform_(torch.empty(2 * zs_dim, 2 * h), fan1))
        self.b1 = nn.Parameter(_uniform_(torch.empty(2 * h), fan1))
        self.w2 = nn.Parameter(_uniform_(torch.empty(2, h, h), h))
        self.b2 = nn.Parameter(_uniform_(torch.empty(2, 1, h), h))
        self.w3 = nn.Parameter(_uniform_(torch.empty(2, h, 1), h))
        self.b3 = nn.Parameter(_uniform_(torch.empty(2, 1, 1), h))


class Policy(nn.Module):
    """Encoder + actor as one module: observation ``[B, obs_dim]`` in, action in [-1, 1] out."""

    def __init__(self, encoder: Encoder, actor: Actor):
        super().__init__()
        self.encoder = encoder
        self.actor = actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, self.encoder.zs(obs))
