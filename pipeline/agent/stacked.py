"""The TD7 networks of K members stacked on a leading member axis, their forwards, and Adam per member.

``Stacked`` holds the parameters of K modules of one class (``networks.Encoder``, ``TwinCritic``,
``Actor``) as ``name -> [K, *shape]``, named and shaped as the module's own parameters, so member
``k``'s slice is that module's state dict. The functions below are those networks' forwards on
``[K, B, ...]`` inputs: every linear layer is one ``torch.baddbmm`` over the K members (one per
head for the twin critic's per-head layers). ``StackedAdam`` is Adam with a mask of members.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from pipeline.agent.networks import avg_l1_norm


class Stacked:
    """Parameters of K modules of one architecture, ``name -> [K, *shape]``.

    All of a member's parameters lie in one row of ``flat [K, P]`` (the parameters are views of
    it), so that copies between networks and the optimiser step treat a member as one tensor.
    With ``requires_grad`` the views are leaf tensors whose ``.grad`` are views of ``grad [K, P]``:
    backward accumulates into them (zero ``grad`` before). A parameter named in ``per_head`` (a
    leading axis of heads, as the twin critic's) is exposed as one view per head, ``name.j``.
    """

    def __init__(self, modules: Sequence[nn.Module], requires_grad: bool, per_head: Sequence[str] = ()):
        names = [n for n, _ in modules[0].named_parameters()]
        shapes = [p.shape for _, p in modules[0].named_parameters()]
        with torch.no_grad():
            self.flat = torch.stack([torch.cat([dict(m.named_parameters())[n].detach().reshape(-1) for n in names])
                                     for m in modules])
        self.k = len(modules)
        self.grad = torch.zeros_like(self.flat) if requires_grad else None
        self.layout: dict[str, tuple[int, torch.Size]] = {}  # name -> (offset in a row, shape)
        self.p: dict[str, torch.Tensor] = {}
        offset = 0
        for name, shape in zip(names, shapes):
            self.layout[name] = (offset, shape)
            parts = [(f"{name}.{j}", shape[1:]) for j in range(shape[0])] if name in per_head else [(name, shape)]
            for part, part_shape in parts:
                size = part_shape.numel()
                view = self.flat[:, offset:offset + size].view(self.k, *part_shape)
                if requires_grad:
                    view.requires_grad_(True)
                    view.grad = self.grad[:, offset:offset + size].view(self.k, *part_shape)
                self.p[part] = view
                offset += size

    def _full(self, name: str) -> torch.Tensor:
        offset, shape = self.layout[name]
        return self.flat[:, offset:offset + shape.numel()].view(self.k, *shape)

    def __getitem__(self, name: str) -> torch.Tensor:
        return self.p[name]

    def tensors(self) -> list[torch.Tensor]:
        return list(self.p.values())

    def member(self, k: int) -> dict[str, torch.Tensor]:
        """Member ``k``'s parameters (copies), a state dict of the plain module."""
        return {n: self._full(n)[k].detach().clone() for n in self.layout}

    @torch.no_grad()
    def copy_(self, src: "Stacked", mask: torch.Tensor | None = None) -> None:
        """``self ← src`` for the members where ``mask`` (bool [K] on the device) is set; all when None."""
        self.flat.copy_(src.flat if mask is None else torch.where(mask.view(-1, 1), src.flat, self.flat))

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {n: self._full(n).detach().cpu().clone() for n in self.layout}

    @torch.no_grad()
    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        if set(state) != set(self.layout):
            raise ValueError(f"stacked parameters {sorted(state)} do not match {sorted(self.layout)}")
        for n in self.layout:
            self._full(n).copy_(state[n])


# --- the forwards of networks.Encoder, Actor, TwinCritic on [K, B, ...] ----------------------------
def _linear(p: Stacked, name: str, x: torch.Tensor) -> torch.Tensor:
    # nn.Linear layout: weight [K, out, in], bias [K, out]
    return torch.baddbmm(p[f"{name}.bias"].unsqueeze(1), x, p[f"{name}.weight"].transpose(1, 2))


def encoder_zs(p: Stacked, obs: torch.Tensor) -> torch.Tensor:
    h = F.elu(_linear(p, "zs1", obs))
    h = F.elu(_linear(p, "zs2", h))
    return avg_l1_norm(_linear(p, "zs3", h))


def encoder_zsa(p: Stacked, zs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    h = F.elu(_linear(p, "zsa1", torch.cat([zs, action], dim=-1)))
    h = F.elu(_linear(p, "zsa2", h))
    return _linear(p, "zsa3", h)


def actor(p: Stacked, obs: torch.Tensor, zs: torch.Tensor) -> torch.Tensor:
    h = avg_l1_norm(_linear(p, "l0", obs))
    h = F.relu(_linear(p, "l1", torch.cat([h, zs], dim=-1)))
    h = F.relu(_linear(p, "l2", h))
    return torch.tanh(_linear(p, "l3", h))


CRITIC_HEADS = ("w1h", "w2", "b2", "w3", "b3")  # TwinCritic parameters with a leading head axis


def critic(p: Stacked, obs: torch.Tensor, action: torch.Tensor, zsa: torch.Tensor, zs: torch.Tensor) -> torch.Tensor:
    """Both heads' Q ``[K, B, 2]`` of ``networks.TwinCritic`` per member (``p`` split per head); the
    shared input ``[zsa, zs]`` of layer 1 goes through one matmul for both heads."""
    h = p["w1h.0"].shape[-1]
    h0 = torch.baddbmm(p["b0"].unsqueeze(1), torch.cat([obs, action], dim=-1), p["w0"])
    h0 = avg_l1_norm(h0.unflatten(-1, (2, h)))  # [K, B, 2, h]
    e = torch.baddbmm(p["b1"].unsqueeze(1), torch.cat([zsa, zs], dim=-1), p["w1e"]).unflatten(-1, (2, h))
    q = []
    for j in range(2):
        h1 = F.elu(torch.baddbmm(e[:, :, j], h0[:, :, j], p[f"w1h.{j}"]))
        h2 = F.elu(torch.baddbmm(p[f"b2.{j}"], h1, p[f"w2.{j}"]))
        q.append(torch.baddbmm(p[f"b3.{j}"], h2, p[f"w3.{j}"]))  # [K, B, 1]
    return torch.cat(q, dim=-1)


class StackedAdam:
    """``torch.optim.Adam`` (its fused kernel, L2 weight decay) for a ``Stacked`` network, per member.

    Every member has its own moments and step count; ``step(active)`` updates only the active
    members' rows, so an inactive member's parameters, moments and step stay exactly as they were.
    A member's row is one tensor for the kernel: the step costs the same for any network size.
    """

    def __init__(self, net: Stacked, lr: float, weight_decay: float = 0.0,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        if net.grad is None:
            raise ValueError("StackedAdam needs a Stacked network with requires_grad")
        self.net, self.lr, self.weight_decay, self.betas, self.eps = net, lr, weight_decay, betas, eps
        self.exp_avg = torch.zeros_like(net.flat)
        self.exp_avg_sq = torch.zeros_like(net.flat)
        self.steps = torch.zeros(net.k, dtype=torch.float32, device=net.flat.device)
        # per member: its rows of (parameters, gradients, exp_avg, exp_avg_sq) and its step
        self._rows = [(net.flat[m], net.grad[m], self.exp_avg[m], self.exp_avg_sq[m], self.steps[m]) for m in range(net.k)]

    def zero_grad(self) -> None:
        self.net.grad.zero_()

    @torch.no_grad()
    def step(self, active: np.ndarray | None = None) -> None:
        rows = self._rows if active is None else [self._rows[m] for m in np.flatnonzero(active)]
        if not rows:
            return
        params, grads, exp_avg, exp_avg_sq, steps = (list(t) for t in zip(*rows))
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(params, grads, exp_avg, exp_avg_sq, [], steps, amsgrad=False, lr=self.lr,
                           beta1=self.betas[0], beta2=self.betas[1], weight_decay=self.weight_decay, eps=self.eps,
                           maximize=False, grad_scale=None, found_inf=None)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {"exp_avg": self.exp_avg.cpu().clone(), "exp_avg_sq": self.exp_avg_sq.cpu().clone(),
                "steps": self.steps.cpu().clone()}

    @torch.no_grad()
    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        for name in ("exp_avg", "exp_avg_sq", "steps"):
            getattr(self, name).copy_(state[name])
