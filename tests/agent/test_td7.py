"""TD7: each member updates as the reference TD7; masks, value clipping, LAP priorities, targets, state, export."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from tests.shipped import td7_config
from pipeline.agent import TD7, TD7Config
from pipeline.agent.td7 import lap_huber
from tests.agent.members import member_networks, reference_networks, reference_of

SMALL = dict(zs_dim=16, encoder_hidden=16, critic_hidden=16, actor_hidden=16, batch_size=8, buffer_size=100,
             target_update_interval=5, start_steps=0)
#: the paper's switches: two replay groups, noise decay, weight decay
GROUPED = dict(SMALL, per_group_replay=True, group_capacity=60, batch_per_group=8, weight_decay=1e-7, noise_decay=True)
OBS, ACT = 3, 2


def _agent(seeds=(0,), n_groups=1, total_env_steps=None, **over) -> TD7:
    return TD7(OBS, ACT, td7_config(**{**SMALL, **over}), seeds=seeds, n_groups=n_groups, total_env_steps=total_env_steps)


def _transitions(rng: np.random.Generator, n: int, n_groups: int = 1, reward_scale: float = 1.0):
    obs = rng.standard_normal((n, OBS))
    group = rng.integers(0, n_groups, n) if n_groups > 1 else np.zeros(n, int)
    return (group, obs, rng.uniform(-1, 1, (n, ACT)), reward_scale * rng.standard_normal(n),
            obs + 0.1 * rng.standard_normal((n, OBS)), rng.random(n) < 0.1)


def _store(agent: TD7, per_member: list[tuple]) -> None:
    agent.store(*(np.stack([t[j] for t in per_member]) for j in range(6)))


def _fill(agent: TD7, n=40, reward=1.0) -> None:
    """The same ``n`` transitions for every member, reward ``reward`` (or one per member)."""
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((n, OBS))
    data = (np.zeros(n, int), obs, rng.uniform(-1, 1, (n, ACT)), np.ones(n), obs + 0.1, rng.random(n) < 0.2)
    rewards = np.broadcast_to(np.asarray(reward, float), (agent.k,))
    _store(agent, [(*data[:3], r * data[3], *data[4:]) for r in rewards])


def _flat(state: dict[str, torch.Tensor]) -> torch.Tensor:
    return torch.cat([v.flatten() for v in state.values()])


def test_lap_huber_is_quadratic_below_the_min_priority_and_linear_above():
    td = torch.tensor([[0.5, 2.0], [0.0, 3.0]])
    assert float(lap_huber(td, 1.0)) == pytest.approx(((0.125 + 2.0) + (0.0 + 3.0)) / 2)


@pytest.mark.parametrize("seeds", [[5], [3, 7, 11]])
def test_every_member_updates_as_a_reference_td7_with_its_seed(seeds):
    # the same initial weights, generator and transitions: losses, every network, priorities and
    # value ranges stay the reference's, update for update, across actor and target updates, with
    # members training at different times on their own data
    k = len(seeds)
    agent = TD7(OBS, ACT, td7_config(**GROUPED), seeds=seeds, n_groups=2, total_env_steps=400)
    refs = [reference_of(agent, m) for m in range(k)]
    rngs = [np.random.default_rng(100 + m) for m in range(k)]
    mask_rng = np.random.default_rng(0)
    tol = dict(rtol=1e-4, atol=1e-5)
    for step in range(30):
        if step % 10 == 0:  # new data for every member, its own; group 1 stays empty at first (it borrows)
            data = [_transitions(r, 6, n_groups=1 if step == 0 else 2, reward_scale=m + 1) for m, r in enumerate(rngs)]
            _store(agent, data)
            for ref, d in zip(refs, data):
                for row in zip(*d):
                    ref.add(row[0], row[1], row[2], row[4], row[3], row[5])
        active = np.ones(k, bool) if k == 1 else mask_rng.random(k) < 0.7
        metrics = agent.train_step(active)
        for m in range(k):
            if not active[m]:
                assert all(np.isnan(float(v[m])) for v in metrics.values())
                continue
            losses = refs[m].train()
            for name in ("encoder_loss", "critic_loss"):
                assert float(metrics[name][m]) == pytest.approx(losses[name], rel=1e-4, abs=1e-5)
            assert ("actor_loss" in losses) == bool(torch.isfinite(metrics["actor_loss"][m]))
    for m, ref in enumerate(refs):
        assert agent.training_steps[m] == ref.training_steps
        ours, theirs = member_networks(agent, m), reference_networks(ref)
        for name in ours:
            torch.testing.assert_close(_flat(ours[name]), _flat(theirs[name]), **tol, msg=name)
        torch.testing.assert_close(agent.replay.priority[m], ref.replay_buffer.priority, **tol)
        torch.testing.assert_close(agent.replay.max_priority[m], torch.tensor(ref.replay_buffer.max_priority), **tol)
        values = [float(v[m]) for v in (agent.value_min, agent.value_max, agent.target_min, agent.target_max)]
        assert values == pytest.approx([ref.min, ref.max, ref.min_target, ref.max_target], rel=1e-4, abs=1e-5)
        assert torch.equal(agent.generators[m].get_state(), ref.rng.get_state())  # the same number of draws
    if k > 1:
        assert len(set(agent.training_steps)) > 1  # the members trained at different times


def _member_state(agent: TD7, k: int) -> dict:
    """Everything of member ``k`` in ``agent.state_dict()``."""
    state = agent.state_dict()
    return {"nets": {n: {p: t[k] for p, t in sd.items()} for n, sd in state["nets"].items()},
            "opts": {n: {f: t[k] for f, t in sd.items()} for n, sd in state["opts"].items()},
            "replay": state["replay"]["members"][k], "generator": state["generators"][k],
            "steps": (state["training_steps"][k], state["env_steps"][k]), "values": state["values"][:, k]}


def _assert_same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _assert_same(a[key], b[key])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    else:
        assert np.array_equal(a, b)


def test_an_inactive_member_is_left_exactly_as_it_was():
    agent = TD7(OBS, ACT, td7_config(**GROUPED), seeds=[0, 1, 2], n_groups=2, total_env_steps=400)
    rng = np.random.default_rng(0)
    _store(agent, [_transitions(rng, 30, n_groups=2) for _ in range(3)])
    for _ in range(7):
        agent.train_step()
    before = _member_state(agent, 1)
    others = [_flat(agent.critic.member(k)) for k in (0, 2)]
    for _ in range(6):  # crosses a target update (interval 5) and actor updates of the active members
        agent.train_step(np.array([True, False, True]))
    _assert_same(_member_state(agent, 1), before)
    assert agent.training_steps.tolist() == [13, 7, 13]
    assert not any(torch.equal(a, _flat(agent.critic.member(k))) for a, k in zip(others, (0, 2)))


def test_targets_are_clipped_to_each_members_running_range_of_the_previous_window():
    agent = _agent(seeds=[0, 1], discount=0.9)
    _fill(agent, reward=[1.0, 2.0])
    # before the first target update the clip range is [0, 0]: targets are the rewards
    agent.train_step()
    assert agent.value_max.tolist() == pytest.approx([1.0, 2.0]) and agent.value_min.tolist() == pytest.approx([1.0, 2.0])
    for _ in range(4):
        agent.train_step()
    assert agent.target_min.tolist() == pytest.approx([1.0, 2.0]) and agent.target_max.tolist() == pytest.approx([1.0, 2.0])
    # now Q' is clipped into [r, r]: every target is r + γ·not_done·r ∈ {r, 1.9 r}
    agent.train_step()
    assert agent.value_max.tolist() == pytest.approx([1.9, 3.8]) and agent.value_min.tolist() == pytest.approx([1.0, 2.0])


def test_priorities_written_are_max_abs_td_clamped_to_one_to_the_alpha():
    agent = _agent()
    _fill(agent, reward=50.0)  # large TD errors on the first update
    agent.train_step()
    _, groups, rows = agent.replay._last
    p = agent.replay.priority[0, groups[0], rows[0]]
    assert (p >= 1.0).all() and float(p.max()) == pytest.approx(49.0**0.4, rel=0.15)
    assert float(agent.replay.max_priority[0, 0]) == pytest.approx(float(p.max()))


def test_targets_and_fixed_encoders_are_hard_copied_every_interval():
    agent = _agent(target_update_interval=3)
    _fill(agent)
    before = agent.fixed_encoder.flat.clone()
    for _ in range(2):
        agent.train_step()
    assert torch.equal(agent.fixed_encoder.flat, before)
    agent.train_step()
    assert torch.equal(agent.fixed_encoder.flat, agent.encoder.flat)
    assert torch.equal(agent.fixed_encoder_target.flat, before)
    assert torch.equal(agent.actor_target.flat, agent.actor.flat)
    assert torch.equal(agent.critic_target.flat, agent.critic.flat)


def test_actor_updates_every_second_step_without_gradients_for_the_critic():
    agent = _agent()
    _fill(agent)
    calls = {"critic": 0}
    for t in agent.critic.tensors():
        t.register_hook(lambda g: calls.__setitem__("critic", calls["critic"] + 1))
    actor_before = agent.actor.flat.clone()
    assert torch.isnan(agent.train_step()["actor_loss"][0])
    assert torch.equal(actor_before, agent.actor.flat)
    calls["critic"] = 0
    assert torch.isfinite(agent.train_step()["actor_loss"][0])
    assert calls["critic"] == len(agent.critic.tensors())  # from the critic loss only, none from the actor loss
    assert not torch.equal(actor_before, agent.actor.flat)
    for name in ("fixed_encoder", "fixed_encoder_target", "critic_target", "actor_target", "checkpoint_actor"):
        net = getattr(agent, name)
        assert net.grad is None and not any(t.requires_grad for t in net.tensors())


def test_a_member_starts_and_learns_as_its_seed_alone_does():
    runs = []
    for seeds in ([0], [0], [1], [1, 0]):
        agent = _agent(seeds=seeds)
        runs.append(_flat(agent.actor.member(len(seeds) - 1)))  # untrained: member k is its seed alone
        _fill(agent)
        for _ in range(12):
            agent.train_step()
        runs.append(_flat(agent.actor.member(0)))
    init = runs[0::2]
    assert torch.equal(init[0], init[1]) and torch.equal(init[0], init[3]) and not torch.equal(init[0], init[2])
    trained = runs[1::2]
    assert torch.equal(trained[0], trained[1]) and not torch.equal(trained[0], trained[2])


def test_state_dict_roundtrip_continues_bit_for_bit_and_names_a_mismatch():
    cfg = td7_config(**GROUPED)
    a = TD7(OBS, ACT, cfg, seeds=[0, 1], n_groups=2, total_env_steps=400)
    rng = np.random.default_rng(0)
    _store(a, [_transitions(rng, 30, n_groups=2) for _ in range(2)])
    for _ in range(7):
        a.train_step(np.array([True, rng.random() < 0.5]))
    b = TD7(OBS, ACT, cfg, seeds=[0, 1], n_groups=2, total_env_steps=400)
    b.load_state_dict(a.state_dict())
    for _ in range(9):
        active = np.array([True, rng.random() < 0.5])
        a.train_step(active)
        b.train_step(active)
    _assert_same(a.state_dict(), b.state_dict())
    with pytest.raises(ValueError, match=r"seeds \[0, 1\], this run \[0, 1, 2\]"):
        TD7(OBS, ACT, cfg, seeds=[0, 1, 2], n_groups=2, total_env_steps=400).load_state_dict(a.state_dict())
    other = td7_config(**{**GROUPED, "critic_hidden": 8})
    with pytest.raises(ValueError, match="critic_hidden"):
        TD7(OBS, ACT, other, seeds=[0, 1], n_groups=2, total_env_steps=400).load_state_dict(a.state_dict())


def test_act_checkpoints_and_export_are_per_member():
    agent = _agent(seeds=[0, 1])
    obs = np.random.default_rng(2).standard_normal((2, 4, OBS)).astype(np.float32)
    a = agent.act(obs)
    assert a.shape == (2, 4, ACT) and a.dtype == np.float64 and np.abs(a).max() <= 1.0
    assert np.array_equal(agent.act(obs, np.full((2, 4, ACT), 10.0)), np.ones((2, 4, ACT)))
    _fill(agent)
    for _ in range(10):
        agent.train_step()
    assert not np.allclose(agent.act(obs), agent.act(obs, use_checkpoint=True))
    agent.save_checkpoint(np.array([False, True]))
    ckpt = agent.act(obs, use_checkpoint=True)
    assert not np.allclose(agent.act(obs)[0], ckpt[0]) and np.allclose(agent.act(obs)[1], ckpt[1])
    for k in range(2):
        policy = torch.jit.script(agent.export_modules(k)["policy"])
        np.testing.assert_allclose(policy(torch.from_numpy(obs[k])).numpy(), ckpt[k], atol=1e-6)
    live = agent.export_modules(0, use_checkpoint=False)["policy"]
    np.testing.assert_allclose(live(torch.from_numpy(obs[0])).numpy(), agent.act(obs)[0], atol=1e-6)


def test_noise_decays_linearly_over_each_members_budget():
    with pytest.raises(ValueError, match="total_env_steps"):
        _agent(noise_decay=True)
    agent = _agent(seeds=[0, 1], total_env_steps=100, noise_decay=True)
    assert agent.exploration_std == pytest.approx([0.1, 0.1])
    _fill(agent, n=25)
    assert agent.env_steps.tolist() == [25, 25]
    assert agent.noise_scale == pytest.approx([0.75, 0.75]) and agent.exploration_std == pytest.approx([0.075, 0.075])
    _fill(agent, n=100)
    assert agent.noise_scale.tolist() == [0.0, 0.0]


def test_per_group_replay_draws_batch_per_group_from_each_group():
    agent = _agent(n_groups=3, per_group_replay=True, group_capacity=30, batch_per_group=4)
    assert agent.replay.n_groups == 3 and agent.replay.capacity == 30
    rng = np.random.default_rng(0)
    agent.store(np.array([[0, 1, 2, 2]]), rng.standard_normal((1, 4, OBS)), np.zeros((1, 4, ACT)), np.ones((1, 4)),
                rng.standard_normal((1, 4, OBS)), np.zeros((1, 4)))
    agent.train_step()
    assert agent.replay._last[1][0].tolist() == [0] * 4 + [1] * 4 + [2] * 4
    assert _agent(n_groups=3).replay.n_groups == 1  # switch off: one buffer


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
def test_runs_unchanged_on_cuda_and_matches_cpu():
    cfg = td7_config(**GROUPED)
    rng = np.random.default_rng(0)
    data = [_transitions(rng, 30, n_groups=2) for _ in range(3)]
    runs = []
    for device in ("cpu", "cuda"):
        agent = TD7(OBS, ACT, cfg, seeds=[0, 1, 2], n_groups=2, device=device, total_env_steps=400)
        _store(agent, data)
        for step in range(12):
            agent.train_step(np.array([True, step % 2 == 0, step % 3 == 0]))
        assert agent.act(np.zeros((3, 2, OBS))).shape == (3, 2, ACT)
        agent.load_state_dict(agent.state_dict())
        runs.append(_flat(agent.critic.member(2)).cpu())
    torch.testing.assert_close(runs[0], runs[1], rtol=1e-3, atol=1e-4)
