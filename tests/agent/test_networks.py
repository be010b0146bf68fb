"""AvgL1Norm, the stacked forwards (equal to the reference TD7's networks per member) and the exported policy."""

from __future__ import annotations

import torch

from pipeline.agent import stacked
from pipeline.agent.networks import Actor, Encoder, Policy, TwinCritic, avg_l1_norm
from tests.agent import reference_td7 as ref
from tests.agent.members import critic_as_reference


def test_avg_l1_norm_gives_unit_mean_abs_per_row_and_is_scale_invariant():
    x = torch.randn(5, 32) * torch.tensor([[0.01], [1.0], [3.0], [100.0], [7.0]])
    y = avg_l1_norm(x)
    torch.testing.assert_close(y.abs().mean(dim=-1), torch.ones(5))
    torch.testing.assert_close(avg_l1_norm(42.0 * x), y)
    torch.testing.assert_close(y / x, (1.0 / x.abs().mean(-1, keepdim=True)).expand_as(x))


def test_avg_l1_norm_of_zeros_is_finite():
    assert torch.equal(avg_l1_norm(torch.zeros(2, 8)), torch.zeros(2, 8))


def test_stacked_forwards_equal_the_reference_networks_of_each_member():
    torch.manual_seed(0)
    obs_dim, action_dim, zs_dim, h, k, b = 6, 2, 8, 16, 3, 9
    encoders = [Encoder(obs_dim, action_dim, zs_dim, h) for _ in range(k)]
    critics = [TwinCritic(obs_dim, action_dim, zs_dim, h) for _ in range(k)]
    actors = [Actor(obs_dim, action_dim, zs_dim, h) for _ in range(k)]
    enc, crit, act = (stacked.Stacked(m, False, per_head=stacked.CRITIC_HEADS if m is critics else ())
                      for m in (encoders, critics, actors))
    obs, action = torch.randn(k, b, obs_dim), torch.rand(k, b, action_dim) * 2 - 1
    zs = stacked.encoder_zs(enc, obs)
    zsa = stacked.encoder_zsa(enc, zs, action)
    q = stacked.critic(crit, obs, action, zsa, zs)
    a = stacked.actor(act, obs, zs)
    assert q.shape == (k, b, 2) and not torch.allclose(q[..., 0], q[..., 1])  # the heads start apart
    for m in range(k):
        r_enc, r_crit, r_act = (ref.Encoder(obs_dim, action_dim, zs_dim, h), ref.Critic(obs_dim, action_dim, zs_dim, h),
                                ref.Actor(obs_dim, action_dim, zs_dim, h))
        r_enc.load_state_dict(encoders[m].state_dict())
        r_crit.load_state_dict(critic_as_reference(critics[m].state_dict()))
        r_act.load_state_dict(actors[m].state_dict())
        with torch.no_grad():
            r_zs = r_enc.zs(obs[m])
            torch.testing.assert_close(zs[m], r_zs, rtol=1e-5, atol=1e-5)
            torch.testing.assert_close(zsa[m], r_enc.zsa(r_zs, action[m]), rtol=1e-5, atol=1e-5)
            torch.testing.assert_close(q[m], r_crit(obs[m], action[m], zsa[m], zs[m]), rtol=1e-5, atol=1e-5)
            torch.testing.assert_close(a[m], r_act(obs[m], r_zs), rtol=1e-5, atol=1e-5)


def test_twin_critic_init_matches_nn_linear_bounds():
    c = TwinCritic(obs_dim=10, action_dim=3, zs_dim=20, hidden=30)
    assert c.w0.abs().max() <= 1 / 13**0.5 and c.w1h.abs().max() <= 1 / (30 + 40) ** 0.5
    assert c.w1h.abs().max() > 0.9 / (30 + 40) ** 0.5


def test_encoder_zs_is_normalised_and_policy_scripts():
    torch.manual_seed(0)
    enc, actor = Encoder(5, 2, zs_dim=12, hidden=16), Actor(5, 2, zs_dim=12, hidden=16)
    obs = torch.randn(4, 5)
    zs = enc(obs)
    assert zs.shape == (4, 12)
    torch.testing.assert_close(zs.abs().mean(-1), torch.ones(4))
    policy = Policy(enc, actor)
    scripted = torch.jit.script(policy)
    a = scripted(obs)
    assert a.shape == (4, 2) and a.abs().max() <= 1.0
    torch.testing.assert_close(a, actor(obs, zs))
