"""AvgL1Norm, the fused twin critic (equal to two separate critics) and the exported policy."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from pipeline.agent.networks import Actor, Encoder, Policy, TwinCritic, avg_l1_norm


def test_avg_l1_norm_gives_unit_mean_abs_per_row_and_is_scale_invariant():
    x = torch.randn(5, 32) * torch.tensor([[0.01], [1.0], [3.0], [100.0], [7.0]])
    y = avg_l1_norm(x)
    torch.testing.assert_close(y.abs().mean(dim=-1), torch.ones(5))
    torch.testing.assert_close(avg_l1_norm(42.0 * x), y)
    torch.testing.assert_close(y / x, (1.0 / x.abs().mean(-1, keepdim=True)).expand_as(x))


def test_avg_l1_norm_of_zeros_is_finite():
    assert torch.equal(avg_l1_norm(torch.zeros(2, 8)), torch.zeros(2, 8))


def _separate_head(c: TwinCritic, i: int, obs, action, zsa, zs):
    h = c.hidden
    w0, b0 = c.w0[:, i * h:(i + 1) * h], c.b0[i * h:(i + 1) * h]
    h0 = avg_l1_norm(torch.cat([obs, action], 1) @ w0 + b0)
    w1 = torch.cat([c.w1h[i], c.w1e[:, i * h:(i + 1) * h]], 0)  # rows: [h0, zsa, zs]
    h1 = F.elu(torch.cat([h0, zsa, zs], 1) @ w1 + c.b1[i * h:(i + 1) * h])
    h2 = F.elu(h1 @ c.w2[i] + c.b2[i, 0])
    return h2 @ c.w3[i] + c.b3[i, 0]


def test_twin_critic_equals_two_separate_td7_critics():
    torch.manual_seed(0)
    c = TwinCritic(obs_dim=6, action_dim=2, zs_dim=8, hidden=16)
    obs, action, zsa, zs = torch.randn(9, 6), torch.rand(9, 2) * 2 - 1, torch.randn(9, 8), torch.randn(9, 8)
    q = c(obs, action, zsa, zs)
    assert q.shape == (9, 2)
    expected = torch.cat([_separate_head(c, i, obs, action, zsa, zs) for i in range(2)], 1)
    torch.testing.assert_close(q, expected, rtol=1e-5, atol=1e-5)
    assert not torch.allclose(q[:, 0], q[:, 1])  # the heads are initialised independently


def test_twin_critic_init_matches_nn_linear_bounds():
    c = TwinCritic(obs_dim=10, action_dim=3, zs_dim=20, hidden=30)
    assert c.w0.abs().max() <= 1 / 13**0.5 and c.w1h.abs().max() <= 1 / (30 + 40) ** 0.5
    assert c.w1h.abs().max() > 0.9 / (30 + 40) ** 0.5


def test_encoder_zs_is_normalised_and_policy_scripts():
    torch.manual_seed(0)
    enc, actor = Encoder(5, 2, zs_dim=12, hidden=16), Actor(5, 2, zs_dim=12, hidden=16)
    obs = torch.randn(4, 5)
    zs = enc.zs(obs)
    torch.testing.assert_close(zs.abs().mean(-1), torch.ones(4))
    assert enc.zsa(zs, torch.zeros(4, 2)).shape == (4, 12)
    policy = Policy(enc, actor)
    scripted = torch.jit.script(policy)
    a = scripted(obs)
    assert a.shape == (4, 2) and a.abs().max() <= 1.0
    torch.testing.assert_close(a, actor(obs, zs))
