"""``pipeline.agent.TD7``'s member k beside the reference TD7: its weights in the reference's layout."""

from __future__ import annotations

import torch

from pipeline.agent import TD7
from tests.agent.reference_td7 import ReferenceTD7

#: the reference's networks, and the agent's of the same role
NETWORKS = ("encoder", "fixed_encoder", "fixed_encoder_target", "critic", "critic_target", "actor", "actor_target",
            "checkpoint_encoder", "checkpoint_actor")


def critic_as_reference(twin: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A ``networks.TwinCritic`` state dict as the reference ``Critic``'s (two heads of ``nn.Linear``)."""
    h = twin["w1h"].shape[-1]
    out = {}
    for j, head in enumerate(("q1", "q2")):
        cols = slice(j * h, (j + 1) * h)
        out.update({
            f"{head}.0.weight": twin["w0"][:, cols].T, f"{head}.0.bias": twin["b0"][cols],
            f"{head}.1.weight": torch.cat([twin["w1h"][j], twin["w1e"][:, cols]], 0).T, f"{head}.1.bias": twin["b1"][cols],
            f"{head}.2.weight": twin["w2"][j].T, f"{head}.2.bias": twin["b2"][j, 0],
            f"{head}.3.weight": twin["w3"][j].T, f"{head}.3.bias": twin["b3"][j, 0],
        })
    return {k: v.contiguous() for k, v in out.items()}


def member_networks(agent: TD7, k: int) -> dict[str, dict[str, torch.Tensor]]:
    """Member ``k``'s nine networks as state dicts in the reference's layout."""
    nets = {name: getattr(agent, name).member(k) for name in NETWORKS}
    return {name: critic_as_reference(sd) if name.startswith("critic") else sd for name, sd in nets.items()}


def reference_networks(ref: ReferenceTD7) -> dict[str, dict[str, torch.Tensor]]:
    return {name: {n: t.detach() for n, t in getattr(ref, name).state_dict().items()} for name in NETWORKS}


def reference_of(agent: TD7, k: int) -> ReferenceTD7:
    """A reference agent with member ``k``'s seed, hyper-parameters and (untrained) weights; empty replay."""
    ref = ReferenceTD7(agent.obs_dim, agent.action_dim, agent.cfg, agent.n_groups, agent.seeds[k], agent.total_env_steps)
    ref.encoder.load_state_dict(agent.encoder.member(k))
    ref.critic.load_state_dict(critic_as_reference(agent.critic.member(k)))
    ref.actor.load_state_dict(agent.actor.member(k))
    ref.copy_networks()
    return ref
