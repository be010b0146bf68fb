"""LAP replay: sampling ∝ priority, priority updates, per-group sub-buffers with their own pointers."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pipeline.agent.replay import LAPReplay


def _buffer(n_groups=1, capacity=10, batch=4, seed=0) -> LAPReplay:
    return LAPReplay(obs_dim=1, action_dim=1, n_groups=n_groups, capacity=capacity, batch_per_group=batch,
                     alpha=0.4, min_priority=1.0, generator=torch.Generator().manual_seed(seed))


def _add(buf: LAPReplay, group, values) -> None:
    values = np.asarray(values, dtype=np.float32)
    buf.add(group, values[:, None], np.zeros((len(values), 1)), values, values[:, None] + 0.5, np.zeros(len(values)))


def test_sampling_frequency_is_proportional_to_priority():
    buf = _buffer(capacity=4, batch=20_000)
    _add(buf, [0, 0, 0, 0], [0, 1, 2, 3])
    buf.priority[0, :4] = torch.tensor([1.0, 2.0, 3.0, 4.0])
    batch = buf.sample()
    freq = np.bincount(batch.obs[:, 0].long().numpy(), minlength=4) / 20_000
    np.testing.assert_allclose(freq, [0.1, 0.2, 0.3, 0.4], atol=0.015)
    torch.testing.assert_close(buf.probabilities(0), torch.tensor([0.1, 0.2, 0.3, 0.4]))


def test_new_transitions_get_the_max_priority_and_updates_raise_it():
    buf = _buffer(capacity=8, batch=3)
    _add(buf, [0, 0, 0], [0, 1, 2])
    assert torch.equal(buf.priority[0, :3], torch.ones(3))
    buf.sample()
    rows = buf._last_i.clone()
    new = torch.tensor([1.5, 2.5, 1.2])
    buf.update_priority(new)
    for r, p in zip(rows.tolist(), new.tolist()):
        assert buf.priority[0, r] in new  # last write wins for a row drawn twice
    assert float(buf.max_priority[0]) == pytest.approx(float(new.max()))
    _add(buf, [0], [3])
    assert float(buf.priority[0, 3]) == pytest.approx(float(new.max()))


def test_reset_max_priority_takes_the_current_maximum():
    buf = _buffer(capacity=8, batch=2)
    _add(buf, [0] * 4, range(4))
    buf.max_priority[0] = 9.0
    buf.priority[0, :4] = torch.tensor([1.0, 3.0, 2.0, 1.0])
    buf.reset_max_priority()
    assert float(buf.max_priority[0]) == 3.0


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
    assert buf.size.tolist() == [5, 3] and buf.ptr.tolist() == [12 % 5, 3]
    # group 0 keeps its last 5 in ring order, group 1 is untouched by group 0's wrap-around
    assert sorted(buf.obs[0, :5, 0].tolist()) == long[-5:]
    assert buf.obs[1, :3, 0].tolist() == short
    assert buf.obs[0, 12 % 5 - 1, 0].item() == long[-1]


def test_each_update_draws_batch_per_group_from_every_group():
    buf = _buffer(n_groups=3, capacity=50, batch=7)
    _add(buf, [0] * 30, np.full(30, 0.0))
    _add(buf, [1] * 5, np.full(5, 1.0))
    _add(buf, [2] * 40, np.full(40, 2.0))
    b = buf.sample()
    assert b.obs.shape == (21, 1)
    assert b.obs[:, 0].tolist() == [0.0] * 7 + [1.0] * 7 + [2.0] * 7
    assert buf._last_i[7:14].max() < 5  # never a slot beyond group 1's size


def test_empty_group_lends_rows_from_a_filled_one():
    buf = _buffer(n_groups=2, capacity=10, batch=3)
    _add(buf, [1, 1], [5, 6])
    b = buf.sample()
    assert b.obs.shape == (6, 1) and set(b.obs[:, 0].tolist()) <= {5.0, 6.0}


def test_several_envs_of_one_group_in_one_call_get_distinct_slots():
    buf = _buffer(n_groups=2, capacity=10, batch=1)
    _add(buf, [0, 0, 1, 0], [1, 2, 3, 4])
    assert buf.obs[0, :3, 0].tolist() == [1, 2, 4] and buf.obs[1, 0, 0].item() == 3


def test_state_roundtrip_restores_contents_pointers_and_priorities():
    buf = _buffer(n_groups=2, capacity=4, batch=3)
    _add(buf, [0, 1, 0, 0, 0, 0], range(6))
    buf.sample()
    buf.update_priority(torch.tensor([2.0, 3.0, 4.0, 5.0, 6.0, 7.0]))
    other = _buffer(n_groups=2, capacity=4, batch=3, seed=1)
    other.load_state_dict(buf.state_dict())
    for g in range(2):
        n = int(buf.size[g])
        for f in ("obs", "next_obs", "reward", "priority"):
            assert torch.equal(getattr(other, f)[g, :n], getattr(buf, f)[g, :n])
    assert torch.equal(other.max_priority, buf.max_priority)
    assert other.ptr.tolist() == buf.ptr.tolist() and other.size.tolist() == buf.size.tolist()
    with pytest.raises(ValueError, match="groups"):
        _buffer(n_groups=3).load_state_dict(buf.state_dict())
