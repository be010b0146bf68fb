"""LAP replay: sampling ∝ priority, priority updates, per-group sub-buffers with their own pointers, per member."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.agent.replay import LAPReplay


def _buffer(n_groups=1, capacity=10, batch=4, seeds=(0,)) -> LAPReplay:
    return LAPReplay(obs_dim=1, action_dim=1, n_groups=n_groups, capacity=capacity, batch_per_group=batch,
                     generators=[torch.Generator().manual_seed(s) for s in seeds], alpha=0.4, min_priority=1.0)


def _add(buf: LAPReplay, group, values) -> None:
    """One transition per value (obs = reward = value, next_obs = value + 0.5); one member's, or ``[K, N]``."""
    values = np.asarray(values, dtype=np.float32).reshape(buf.k, -1)
    group = np.asarray(group).reshape(buf.k, -1)
    buf.add(group, values[..., None], np.zeros((*values.shape, 1)), values, values[..., None] + 0.5, np.zeros(values.shape))


def _rows(buf: LAPReplay) -> tuple[torch.Tensor, torch.Tensor]:
    """Groups and slots of the last sample's rows, ``[K, G·B]`` each."""
    return buf._last[1], buf._last[2]


def test_sampling_frequency_is_proportional_to_priority():
    buf = _buffer(capacity=4, batch=20_000)
    _add(buf, [0, 0, 0, 0], [0, 1, 2, 3])
    buf.priority[0, 0, :4] = torch.tensor([1.0, 2.0, 3.0, 4.0])
    batch = buf.sample()
    freq = np.bincount(batch.obs[0, :, 0].long().numpy(), minlength=4) / 20_000
    np.testing.assert_allclose(freq, [0.1, 0.2, 0.3, 0.4], atol=0.015)
    torch.testing.assert_close(buf.probabilities(0, 0), torch.tensor([0.1, 0.2, 0.3, 0.4]))


def test_new_transitions_get_the_max_priority_and_updates_raise_it():
    buf = _buffer(capacity=8, batch=3)
    _add(buf, [0, 0, 0], [0, 1, 2])
    assert torch.equal(buf.priority[0, 0, :3], torch.ones(3))
    buf.sample()
    rows = _rows(buf)[1][0].clone()
    new = torch.tensor([[1.5, 2.5, 1.2]])
    buf.update_priority(new)
    for r in rows.tolist():
        assert buf.priority[0, 0, r] in new  # last write wins for a row drawn twice
    assert float(buf.max_priority[0, 0]) == pytest.approx(float(new.max()))
    _add(buf, [0], [3])
    assert float(buf.priority[0, 0, 3]) == pytest.approx(float(new.max()))


def test_reset_max_priority_takes_the_current_maximum():
    buf = _buffer(capacity=8, batch=2)
    _add(buf, [0] * 4, range(4))
    buf.max_priority[0, 0] = 9.0
    buf.priority[0, 0, :4] = torch.tensor([1.0, 3.0, 2.0, 1.0])
    buf.reset_max_priority()
    assert float(buf.max_priority[0, 0]) == 3.0


def test_groups_written_at_different_rates_wrap_independently():
    buf = _buffer(n_groups=2, capacity=5, batch=2)
    # group 0: a long movement, 12 transitions; group 1: a short one, 3; interleaved like two envs
    long, short = list(range(100, 112)), [200, 201, 202]
    for k in range(12):
        groups, vals = [0], [long[k]]
        if k < 3:
            groups.append(1)
            vals.append(short[k])
        _add(buf, groups, vals)
    assert buf.size[0].tolist() == [5, 3] and buf.ptr[0].tolist() == [12 % 5, 3]
    # group 0 keeps its last 5 in ring order, group 1 is untouched by group 0's wrap-around
    assert sorted(buf.obs[0, 0, :5, 0].tolist()) == long[-5:]
    assert buf.obs[0, 1, :3, 0].tolist() == short
    assert buf.obs[0, 0, 12 % 5 - 1, 0].item() == long[-1]


def test_each_update_draws_batch_per_group_from_every_group():
    buf = _buffer(n_groups=3, capacity=50, batch=7)
    _add(buf, [0] * 30, np.full(30, 0.0))
    _add(buf, [1] * 5, np.full(5, 1.0))
    _add(buf, [2] * 40, np.full(40, 2.0))
    b = buf.sample()
    assert b.obs.shape == (1, 21, 1)
    assert b.obs[0, :, 0].tolist() == [0.0] * 7 + [1.0] * 7 + [2.0] * 7
    assert _rows(buf)[1][0, 7:14].max() < 5  # never a slot beyond group 1's size


def test_empty_group_lends_rows_from_a_filled_one():
    buf = _buffer(n_groups=2, capacity=10, batch=3)
    _add(buf, [1, 1], [5, 6])
    b = buf.sample()
    assert b.obs.shape == (1, 6, 1) and set(b.obs[0, :, 0].tolist()) <= {5.0, 6.0}
    with pytest.raises(RuntimeError, match="empty replay buffer"):
        _buffer().sample()


def test_several_envs_of_one_group_in_one_call_get_distinct_slots():
    buf = _buffer(n_groups=2, capacity=10, batch=1)
    _add(buf, [0, 0, 1, 0], [1, 2, 3, 4])
    assert buf.obs[0, 0, :3, 0].tolist() == [1, 2, 4] and buf.obs[0, 1, 0, 0].item() == 3


def test_members_have_their_own_pointers_and_draw_only_when_active():
    buf = _buffer(n_groups=2, capacity=4, batch=2, seeds=(0, 1))
    _add(buf, [[0, 0, 1], [1, 1, 1]], [[1, 2, 3], [4, 5, 6]])
    assert buf.size.tolist() == [[2, 1], [0, 3]] and buf.ptr.tolist() == [[2, 1], [0, 3]]
    assert buf.obs[1, 1, :3, 0].tolist() == [4, 5, 6] and buf.obs[0, 1, 0, 0].item() == 3
    first = buf.sample()
    assert set(first.obs[1, :, 0].tolist()) <= {4.0, 5.0, 6.0}  # member 1's empty group 0 borrows its group 1
    gen_1 = buf.generators[1].get_state()
    rows_1 = [r[1].clone() for r in _rows(buf)]
    buf.sample(np.array([True, False]))
    assert torch.equal(buf.generators[1].get_state(), gen_1)  # not advanced
    assert all(torch.equal(r[1], old) for r, old in zip(_rows(buf), rows_1))  # given its last rows again
    before = buf.priority[1].clone()
    buf.update_priority(torch.full((2, 4), 3.0), mask=torch.tensor([True, False]))
    assert torch.equal(buf.priority[1], before) and float(buf.max_priority[0].max()) == 3.0
    assert buf.max_priority[1].tolist() == [1.0, 1.0]


def test_state_roundtrip_restores_contents_pointers_and_priorities():
    buf = _buffer(n_groups=2, capacity=4, batch=3, seeds=(0, 1))
    _add(buf, [[0, 1, 0, 0, 0, 0], [1, 1, 0, 1, 1, 1]], [range(6), range(10, 16)])
    buf.sample()
    buf.update_priority(torch.arange(2.0, 14.0).view(2, 6))
    other = _buffer(n_groups=2, capacity=4, batch=3, seeds=(5, 6))
    other.load_state_dict(buf.state_dict())
    for k in range(2):
        for g in range(2):
            n = int(buf.size[k, g])
            for f in ("obs", "next_obs", "reward", "priority"):
                assert torch.equal(getattr(other, f)[k, g, :n], getattr(buf, f)[k, g, :n])
    assert torch.equal(other.max_priority, buf.max_priority)
    assert other.ptr.tolist() == buf.ptr.tolist() and other.size.tolist() == buf.size.tolist()
    assert all(torch.equal(a, b) for a, b in zip(other._last, buf._last))
    with pytest.raises(ValueError, match="groups"):
        _buffer(n_groups=3, seeds=(0, 1)).load_state_dict(buf.state_dict())
    with pytest.raises(ValueError, match="members"):
        _buffer(n_groups=2).load_state_dict(buf.state_dict())
