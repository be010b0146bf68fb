"""LAP prioritised replay (Fujimoto et al. 2020) of K members, one sub-buffer per movement group.

Every member ``k`` and group ``g`` has its own ring buffer of ``capacity`` transitions, its own
write pointer and size, its own LAP priorities and its own running maximum priority, so groups
written at different rates never overwrite each other (the authors' shared pointer did:
docs/model.md §8.6). Each update draws ``batch_per_group`` transitions from every group, inside
the group with probability ``p_i / Σ_j p_j`` where ``p = max(|δ|, min_priority)^α`` is the stored
priority. A group that is still empty lends its rows to a non-empty one, so a batch always has
``n_groups × batch_per_group`` rows per member. With one group this is TD7's LAP buffer.

Storage is ``[K, G, capacity, ...]`` torch tensors on ``device``; sampling and priority updates
never leave it, and one sampling op serves every member. Member ``k`` draws its uniforms from its
own generator ``generators[k]``; ``sample(active)`` draws only for the active members (an inactive
one is given its last rows again, and its generator is not advanced), and
``update_priority(p, mask)`` writes only the masked members' priorities.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch


@dataclass
class Batch:
    """Per member a flat batch, group-major: rows ``g·B … (g+1)·B − 1`` come from group ``g`` (or its lender)."""

    obs: torch.Tensor  # [K, G·B, obs_dim]
    action: torch.Tensor  # [K, G·B, action_dim]
    reward: torch.Tensor  # [K, G·B, 1]
    next_obs: torch.Tensor  # [K, G·B, obs_dim]
    not_done: torch.Tensor  # [K, G·B, 1]: 0 where the episode terminated (not where it was truncated)
    teacher: torch.Tensor | None = None  # [K, G·B, action_dim]: a teacher's action at obs (``teacher=True``)


class LAPReplay:
    """The K members' grouped LAP buffers (module docstring); ``generators[k]`` is member k's."""

    def __init__(self, obs_dim: int, action_dim: int, n_groups: int, capacity: int, batch_per_group: int,
                 generators: Sequence[torch.Generator], alpha: float = 0.4, min_priority: float = 1.0,
                 device: str | torch.device = "cpu", teacher: bool = False):
        self.k, self.n_groups, self.capacity, self.batch_per_group = len(generators), n_groups, capacity, batch_per_group
        self.alpha, self.min_priority = alpha, min_priority
        self.device = torch.device(device)
        self.generators = list(generators)
        shape = (self.k, n_groups, capacity)
        f32 = dict(dtype=torch.float32, device=self.device)
        self.obs = torch.empty(*shape, obs_dim, **f32)  # untouched memory until filled
        self.action = torch.empty(*shape, action_dim, **f32)
        self.reward = torch.empty(*shape, 1, **f32)
        self.next_obs = torch.empty(*shape, obs_dim, **f32)
        self.not_done = torch.empty(*shape, 1, **f32)
        self.teacher = torch.empty(*shape, action_dim, **f32) if teacher else None
        self.priority = torch.zeros(*shape, **f32)
        self.max_priority = torch.ones(self.k, n_groups, **f32)
        self.ptr = np.zeros((self.k, n_groups), dtype=np.int64)
        self.size = np.zeros((self.k, n_groups), dtype=np.int64)
        self._members = torch.arange(self.k, device=self.device).view(-1, 1, 1)
        self._src: tuple[torch.Tensor, torch.Tensor] | None = None
        self._last: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None

    def add(self, group, obs, action, reward, next_obs, terminated, teacher=None) -> None:
        """Append N transitions per member: ``group`` int [K, N], the rest ``[K, N, ...]`` (``teacher``:
        the teacher's actions, required where the buffer keeps them)."""
        group = np.asarray(group, dtype=np.int64).reshape(self.k, -1)
        if group.size and (group.min() < 0 or group.max() >= self.n_groups):
            raise ValueError(f"group index out of range [0, {self.n_groups}): {group}")
        n = group.shape[1]
        slots = np.empty_like(group)
        for k in range(self.k):
            for j, g in enumerate(group[k]):  # sequential: several envs of one group get distinct slots
                slots[k, j] = self.ptr[k, g]
                self.ptr[k, g] = (self.ptr[k, g] + 1) % self.capacity
                self.size[k, g] = min(self.size[k, g] + 1, self.capacity)
        ki = torch.arange(self.k, device=self.device).repeat_interleave(n)
        gi, si = (torch.as_tensor(x.reshape(-1), device=self.device) for x in (group, slots))
        as_t = lambda x, d: torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device).reshape(self.k * n, d)  # noqa: E731
        self.obs[ki, gi, si] = as_t(obs, -1)
        self.action[ki, gi, si] = as_t(action, -1)
        self.reward[ki, gi, si] = as_t(reward, 1)
        self.next_obs[ki, gi, si] = as_t(next_obs, -1)
        self.not_done[ki, gi, si] = 1.0 - as_t(terminated, 1)
        if self.teacher is not None:
            if teacher is None:
                raise ValueError("this replay keeps a teacher's actions: add() needs them")
            self.teacher[ki, gi, si] = as_t(teacher, -1)
        self.priority[ki, gi, si] = self.max_priority[ki, gi]
        self._src = None

    def _sources(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Per member and group: the group drawn from (itself, or a lender) [K, G, 1], and its size."""
        if self._src is None:
            src = np.empty((self.k, self.n_groups), dtype=np.int64)
            for k in range(self.k):
                filled = np.flatnonzero(self.size[k] > 0)
                if filled.size == 0:
                    raise RuntimeError(f"cannot sample from an empty replay buffer (member {k})")
                src[k] = np.where(self.size[k] > 0, np.arange(self.n_groups), filled[np.arange(self.n_groups) % filled.size])
            sizes = np.take_along_axis(self.size, src, axis=1)
            self._lending = bool((src != np.arange(self.n_groups)).any())
            self._src = (torch.as_tensor(src, device=self.device).unsqueeze(-1),
                         torch.as_tensor(sizes, device=self.device).unsqueeze(-1))
        return self._src

    def sample(self, active: np.ndarray | None = None) -> Batch:
        """``batch_per_group`` rows per member and group, ∝ priority; fields ``[K, G·B, ...]``."""
        src, sizes = self._sources()
        n = int(self.size.max())
        csum = self.priority[:, :, :n].cumsum(dim=-1)  # [K, G, n]
        if self._lending:  # an empty group draws from its lender's cumulative priorities
            csum = csum.gather(1, src.expand(-1, -1, n))
        shape = (self.n_groups, self.batch_per_group)
        u = torch.stack([torch.rand(shape, device=self.device, generator=g) if active is None or active[k]
                         else torch.zeros(shape, device=self.device) for k, g in enumerate(self.generators)])
        idx = torch.searchsorted(csum, u * csum[..., -1:], right=True)
        idx = torch.minimum(idx, sizes - 1)  # guards u == total after rounding
        ki, gi, si = (t.expand_as(idx).reshape(self.k, -1) for t in (self._members, src, idx))
        rows = (gi, si)
        if active is not None and not np.all(active) and self._last is not None:  # inactive: keep their last rows
            keep = torch.as_tensor(np.asarray(active), device=self.device).view(-1, 1)
            rows = tuple(torch.where(keep, new, old) for new, old in zip(rows, self._last[1:]))
        self._last = (ki, *rows)
        flat = ((ki * self.n_groups + rows[0]) * self.capacity + rows[1]).reshape(-1)  # rows of [K·G·capacity, ·]

        def take(field: torch.Tensor) -> torch.Tensor:  # field[ki, gi, si], by one index_select (4× faster)
            return field.reshape(-1, field.shape[-1]).index_select(0, flat).view(self.k, -1, field.shape[-1])

        return Batch(take(self.obs), take(self.action), take(self.reward), take(self.next_obs), take(self.not_done),
                     None if self.teacher is None else take(self.teacher))

    def update_priority(self, priority: torch.Tensor, mask: torch.Tensor | None = None) -> None:
        """Priorities ``[K, G·B]`` of the last ``sample()``'s rows, for the members where ``mask`` (bool [K])."""
        ki, gi, si = self._last
        priority = priority.detach().to(self.priority.dtype)
        if mask is not None:
            priority = torch.where(mask.view(-1, 1), priority, self.priority[ki, gi, si])
        self.priority[ki, gi, si] = priority
        floor = priority if mask is None else torch.where(mask.view(-1, 1), priority, 0.0)
        self.max_priority.view(-1).scatter_reduce_(0, (ki * self.n_groups + gi).view(-1), floor.view(-1), reduce="amax")

    def reset_max_priority(self, mask: torch.Tensor | None = None) -> None:
        """Max priority := max over stored priorities, per group of the masked members (all when None)."""
        n = int(self.size.max())
        if n:
            new = self.priority[:, :, :n].amax(dim=-1).clamp_min(self.min_priority**self.alpha)
            self.max_priority = new if mask is None else torch.where(mask.view(-1, 1), new, self.max_priority)

    def probabilities(self, k: int, group: int = 0) -> torch.Tensor:
        """Sampling probability of each filled slot of member ``k``'s ``group``."""
        p = self.priority[k, group, : self.size[k, group]]
        return p / p.sum()

    # --- state ---
    _FIELDS = ("obs", "action", "reward", "next_obs", "not_done", "priority")

    @property
    def _fields(self) -> tuple[str, ...]:
        return self._FIELDS + (("teacher",) if self.teacher is not None else ())

    def _member_state(self, k: int) -> dict[str, Any]:
        """Member ``k``'s buffer: pointers, sizes, max priorities and, per group, its filled slots only
        (a 1e6 buffer that holds 1e4 transitions is not written whole)."""
        last = None if self._last is None else tuple(t[k].cpu() for t in self._last[1:])
        return {"ptr": self.ptr[k].copy(), "size": self.size[k].copy(), "max_priority": self.max_priority[k].cpu().clone(),
                "groups": [{f: getattr(self, f)[k, g, : self.size[k, g]].cpu().clone() for f in self._fields}
                           for g in range(self.n_groups)], "last": last}

    def state_dict(self) -> dict[str, Any]:
        return {"members": [self._member_state(k) for k in range(self.k)]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        members = state["members"]
        if len(members) != self.k or any(len(m["groups"]) != self.n_groups for m in members):
            raise ValueError(f"replay state has {len(members)} members, this buffer {self.k} × {self.n_groups} groups")
        lasts = []
        for k, m in enumerate(members):
            for g, fields in enumerate(m["groups"]):
                n = int(m["size"][g])
                if n > self.capacity:
                    raise ValueError(f"replay state holds {n} transitions in member {k} group {g}, capacity {self.capacity}")
                for f, value in fields.items():
                    getattr(self, f)[k, g, :n] = value.to(self.device)
                self.priority[k, g, n:] = 0.0
            self.ptr[k], self.size[k] = m["ptr"], m["size"]
            self.max_priority[k] = m["max_priority"].to(self.device)
            lasts.append(m["last"])
        if any(last is None for last in lasts):
            self._last = None
        else:
            gi, si = (torch.stack([last[j] for last in lasts]).to(self.device) for j in (0, 1))
            self._last = (self._members.view(-1, 1).expand_as(gi).contiguous(), gi, si)
        self._src = None
