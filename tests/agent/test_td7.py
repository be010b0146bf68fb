"""TD7 update: value clipping, LAP loss and priorities, targets, determinism, state, devices."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.agent import TD7, TD7Config
from pipeline.agent.td7 import lap_huber

SMALL = dict(zs_dim=16, encoder_hidden=16, critic_hidden=16, actor_hidden=16, batch_size=8, buffer_size=100,
             target_update_interval=5, start_steps=0)


def _agent(seed=0, **over) -> TD7:
    return TD7(obs_dim=3, action_dim=2, cfg=TD7Config(**{**SMALL, **over}), seed=seed)


def _fill(agent: TD7, n=40, seed=0, reward=1.0) -> None:
    rng = np.random.default_rng(seed)
    obs = rng.standard_normal((n, 3))
    agent.store(np.zeros(n, int), obs, rng.uniform(-1, 1, (n, 2)), np.full(n, reward), obs + 0.1, rng.random(n) < 0.2)


def test_lap_huber_is_quadratic_below_the_min_priority_and_linear_above():
    td = torch.tensor([[0.5, 2.0], [0.0, 3.0]])
    assert float(lap_huber(td, 1.0)) == pytest.approx(((0.125 + 2.0) + (0.0 + 3.0)) / 2)


def test_targets_are_clipped_to_the_running_range_of_the_previous_window():
    agent = _agent(discount=0.9)
    _fill(agent, reward=1.0)
    # before the first target update the clip range is [0, 0]: targets are the rewards
    agent.train_step()
    assert float(agent.value_max) == pytest.approx(1.0) and float(agent.value_min) == pytest.approx(1.0)
    for _ in range(4):
        agent.train_step()
    assert (float(agent.target_min), float(agent.target_max)) == pytest.approx((1.0, 1.0))
    # now Q' is clipped into [1, 1]: every target is r + γ·not_done·1 ∈ {1, 1.9}
    agent.train_step()
    assert float(agent.value_max) == pytest.approx(1.9) and float(agent.value_min) == pytest.approx(1.0)


def test_priorities_written_are_max_abs_td_clamped_to_one_to_the_alpha():
    agent = _agent()
    _fill(agent, reward=50.0)  # large TD errors on the first update
    agent.train_step()
    rows = agent.replay._last_i
    p = agent.replay.priority[0, rows]
    assert (p >= 1.0).all() and float(p.max()) == pytest.approx(49.0**0.4, rel=0.15)
    assert float(agent.replay.max_priority[0]) == pytest.approx(float(p.max()))


def test_targets_and_fixed_encoders_are_hard_copied_every_interval():
    agent = _agent(target_update_interval=3)
    _fill(agent)
    before = [p.clone() for p in agent.fixed_encoder.parameters()]
    for _ in range(2):
        agent.train_step()
    assert all(torch.equal(a, b) for a, b in zip(agent.fixed_encoder.parameters(), before))
    agent.train_step()
    assert all(torch.equal(a, b) for a, b in zip(agent.fixed_encoder.parameters(), agent.encoder.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(agent.fixed_encoder_target.parameters(), before))
    assert all(torch.equal(a, b) for a, b in zip(agent.actor_target.parameters(), agent.actor.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(agent.critic_target.parameters(), agent.critic.parameters()))


def test_actor_updates_every_second_step_without_gradients_for_critic_or_encoders():
    agent = _agent()
    _fill(agent)
    calls = {"critic": 0}
    for p in agent.critic.parameters():
        p.register_hook(lambda g: calls.__setitem__("critic", calls["critic"] + 1))
    n_critic = len(list(agent.critic.parameters()))
    actor_before = [p.clone() for p in agent.actor.parameters()]
    assert "actor_loss" not in agent.train_step()
    assert all(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters()))
    calls["critic"] = 0
    assert "actor_loss" in agent.train_step()
    assert calls["critic"] == n_critic  # from the critic loss only, none from the actor loss
    assert not any(torch.equal(a, b) for a, b in zip(actor_before, agent.actor.parameters()))
    frozen = ("fixed_encoder", "fixed_encoder_target", "critic_target", "actor_target", "checkpoint_actor")
    assert not any(p.requires_grad for n in frozen for p in getattr(agent, n).parameters())


def test_same_seed_same_weights_other_seed_other_weights():
    runs = []
    for seed in (0, 0, 1):
        agent = _agent(seed=seed)
        _fill(agent)
        for _ in range(12):
            agent.train_step()
        runs.append(torch.cat([p.flatten() for p in agent.actor.parameters()]))
    assert torch.equal(runs[0], runs[1]) and not torch.equal(runs[0], runs[2])


def test_state_dict_roundtrip_continues_bit_for_bit():
    a = _agent()
    _fill(a)
    for _ in range(7):
        a.train_step()
    b = _agent(seed=5)
    b.load_state_dict(a.state_dict())
    for _ in range(9):
        a.train_step()
        b.train_step()
    for n in TD7._NETS:
        for pa, pb in zip(getattr(a, n).parameters(), getattr(b, n).parameters()):
            assert torch.equal(pa, pb), n
    assert torch.equal(a.replay.priority, b.replay.priority)


def test_loading_a_state_of_another_configuration_names_the_difference():
    state = _agent().state_dict()
    with pytest.raises(ValueError, match="critic_hidden"):
        _agent(critic_hidden=32).load_state_dict(state)


def test_act_is_in_bounds_uses_the_checkpoint_and_adds_noise():
    agent = _agent()
    obs = np.random.default_rng(0).standard_normal((5, 3))
    a = agent.act(obs)
    assert a.shape == (5, 2) and np.abs(a).max() <= 1.0
    assert np.array_equal(agent.act(obs, np.full((5, 2), 10.0)), np.ones((5, 2)))
    _fill(agent)
    for _ in range(10):
        agent.train_step()
    assert not np.allclose(agent.act(obs), agent.act(obs, use_checkpoint=True))
    agent.save_checkpoint()
    assert np.allclose(agent.act(obs), agent.act(obs, use_checkpoint=True))


def test_noise_decays_linearly_over_the_budget():
    with pytest.raises(ValueError, match="total_env_steps"):
        _agent(noise_decay=True)
    agent = TD7(3, 2, TD7Config(**SMALL, noise_decay=True), total_env_steps=100)
    assert agent.exploration_std == pytest.approx(0.1)
    _fill(agent, n=25)
    assert agent.noise_scale == pytest.approx(0.75) and agent.exploration_std == pytest.approx(0.075)
    _fill(agent, n=100)
    assert agent.noise_scale == 0.0


def test_per_group_replay_draws_batch_per_group_from_each_group():
    agent = TD7(3, 2, TD7Config(**SMALL, per_group_replay=True, group_capacity=30, batch_per_group=4), n_groups=3)
    assert agent.replay.n_groups == 3 and agent.replay.capacity == 30
    rng = np.random.default_rng(0)
    agent.store(np.array([0, 1, 2, 2]), rng.standard_normal((4, 3)), np.zeros((4, 2)), np.ones(4),
                rng.standard_normal((4, 3)), np.zeros(4))
    agent.train_step()
    assert agent.replay._last_g.tolist() == [0] * 4 + [1] * 4 + [2] * 4
    assert TD7(3, 2, TD7Config(**SMALL), n_groups=3).replay.n_groups == 1  # switch off: one buffer


def test_export_modules_script_and_match_act():
    agent = _agent()
    mods = agent.export_modules()
    policy = torch.jit.script(mods["policy"])
    obs = np.random.default_rng(1).standard_normal((4, 3)).astype(np.float32)
    np.testing.assert_allclose(policy(torch.from_numpy(obs)).numpy(), agent.act(obs, use_checkpoint=True), atol=1e-6)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_runs_unchanged_on_cuda():
    agent = TD7(3, 2, TD7Config(**SMALL), device="cuda")
    _fill(agent)
    for _ in range(6):
        agent.train_step()
    assert agent.act(np.zeros((2, 3))).shape == (2, 2)
    agent.load_state_dict(agent.state_dict())
