"""Trainer over SAME_STEP vector envs: stored transitions, groups, events, bursts and checkpoints
(as the reference TD7 selects them), independent members and bit-for-bit resume."""

from __future__ import annotations

import io

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode

from tests.shipped import td7_config
from pipeline.agent import Checkpointed, EpisodeEnd, TD7, TD7Config, Trained, Trainer
from tests.agent.reference_td7 import ReferenceTD7

SMALL = dict(zs_dim=16, encoder_hidden=16, critic_hidden=16, actor_hidden=16, batch_size=16, target_update_interval=10)


class Countdown(gym.Env):
    """obs = [steps left]; terminates when it reaches 0; group = episodes started % 2 (+ env id)."""

    def __init__(self, length: int = 3, env_id: int = 0):
        self.observation_space = gym.spaces.Box(-10, 10, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1, 1, (1,), np.float32)
        self.length, self.env_id, self.episodes = length, env_id, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.left = self.length
        self.episodes += 1
        return np.array([self.left], np.float32), {"group": (self.episodes + self.env_id) % 2}

    def step(self, action):
        self.left -= 1
        return np.array([self.left], np.float32), 1.0, self.left == 0, False, {"group": -1}


def _vec(make, n):
    return gym.vector.SyncVectorEnv([lambda i=i: make(i) for i in range(n)], autoreset_mode=AutoresetMode.SAME_STEP)


def _pendulum(n=2, limit=25):
    return gym.make_vec("Pendulum-v1", num_envs=n, vectorization_mode="sync", max_episode_steps=limit,
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})


def _trainer(cfg: TD7Config, seeds=(0,), make_env=_pendulum, n_groups=1) -> Trainer:
    envs = [make_env() for _ in seeds]
    obs_dim = envs[0].single_observation_space.shape[0]
    return Trainer(envs, TD7(obs_dim, 1, cfg, seeds=seeds, n_groups=n_groups), seeds=seeds)


def _weights(nets: dict[str, torch.nn.Module]) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for m in nets.values() for p in m.parameters()])


def _events(events):
    return [(type(e).__name__, e.env_steps, getattr(e, "training_steps", None), getattr(e, "n_updates", None))
            for e in events]


def _returns(events):
    return [e.episode_return for e in events if isinstance(e, EpisodeEnd)]


def test_time_limit_ends_are_stored_not_done_with_the_final_observation():
    trainer = _trainer(td7_config(**SMALL, start_steps=1000), make_env=lambda: _pendulum(n=2, limit=5))
    episodes = []
    trainer.run(12, lambda e: episodes.append(e) if isinstance(e, EpisodeEnd) else None)
    rb = trainer.agent.replay
    assert rb.size[0, 0] == 24 and torch.equal(rb.not_done[0, 0, :24], torch.ones(24, 1))
    obs, nxt = rb.obs[0, 0, :24].view(12, 2, 3), rb.next_obs[0, 0, :24].view(12, 2, 3)  # [step, env, obs]
    for t in range(11):
        if t % 5 == 4:  # last step of an episode: next_obs is the final obs, not the next episode's first
            assert not torch.allclose(nxt[t], obs[t + 1])
        else:
            assert torch.equal(nxt[t], obs[t + 1])
    assert len(episodes) == 4 and all(e.truncated and e.length == 5 for e in episodes)
    # stored in [-1, 1], not the env's [-2, 2]; only the filled slots: the rest is uninitialised
    # (torch.empty) memory, whose content depends on what the process freed before
    assert rb.action[0, 0, :24].abs().max() <= 1.0


def test_terminal_transitions_and_groups_come_from_each_episodes_reset_info():
    cfg = td7_config(**SMALL, start_steps=1000, per_group_replay=True, group_capacity=20)
    trainer = _trainer(cfg, make_env=lambda: _vec(lambda i: Countdown(3, env_id=i), 2), n_groups=2)
    events = []
    trainer.run(6, events.append)
    rb = trainer.agent.replay
    # env 0 episodes: groups 1, 0; env 1: 0, 1 → each group holds 2 episodes × 3 steps
    assert rb.size[0].tolist() == [6, 6]
    for g in range(2):
        assert rb.not_done[0, g, :6, 0].tolist() == [1, 1, 0] * 2
        assert rb.next_obs[0, g, :6, 0].tolist() == [2, 1, 0] * 2
    ends = [e for e in events if isinstance(e, EpisodeEnd)]
    assert sorted((e.env_index, e.group) for e in ends) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert all(e.episode_return == 3.0 and not e.truncated for e in ends)


def test_training_starts_after_start_steps_and_emits_checkpoints():
    trainer = _trainer(td7_config(**SMALL, start_steps=40), make_env=lambda: _pendulum(n=2, limit=20))
    events = []
    trainer.run(60, events.append)
    trained = [e for e in events if isinstance(e, Trained)]
    assert trained and trained[0].env_steps > 40
    assert trainer.agent.training_steps[0] == sum(e.n_updates for e in trained) == 120 - 40
    assert any(isinstance(e, Checkpointed) for e in events)


def test_without_checkpoints_updates_follow_updates_per_transition():
    cfg = td7_config(**SMALL, start_steps=20, use_checkpoints=False, updates_per_transition=0.125)
    trainer = _trainer(cfg, make_env=lambda: _pendulum(n=4, limit=20))
    trainer.run(25)
    assert trainer.agent.training_steps[0] == (100 - 20) // 8


def test_callback_returning_true_stops_the_run():
    trainer = _trainer(td7_config(**SMALL, start_steps=1000), make_env=lambda: _pendulum(n=1, limit=5))
    assert trainer.run(100, lambda e: isinstance(e, EpisodeEnd)) == 5 and trainer.env_steps == 5


def test_checkpoints_and_bursts_are_the_reference_td7s():
    # one env: the transitions since a burst are the assessed episodes' lengths, as in the reference;
    # assessments of up to 2 episodes, then of 3 after 60 updates (the best minimum return × 0.9)
    cfg = td7_config(**SMALL, start_steps=0, max_eps_early=2, max_eps_late=3, steps_before_checkpointing=60)
    trainer = _trainer(cfg, make_env=lambda: _pendulum(n=1, limit=5))
    events = []
    trainer.run(250, events.append)
    ours = []  # per episode: return, length, checkpointed, updates run
    for e in events:
        if isinstance(e, EpisodeEnd):
            ours.append([e.episode_return, e.length, False, 0])
        elif isinstance(e, Checkpointed):
            ours[-1][2] = True
        else:
            ours[-1][3] = e.n_updates
    ref = ReferenceTD7(3, 1, cfg)
    rng = np.random.default_rng(0)
    for _ in range(20):  # the decisions do not depend on what is learnt
        ref.add(0, rng.standard_normal(3), rng.uniform(-1, 1, 1), rng.standard_normal(3), -1.0, False)
    checkpointed = []
    ref.checkpoint_actor.load_state_dict = lambda state: checkpointed.append(ref.training_steps)
    theirs = []
    for ep_return, length, _, _ in ours:
        updates, checkpoints = ref.training_steps, len(checkpointed)
        ref.maybe_train_and_checkpoint(length, ep_return)
        theirs.append([ep_return, length, len(checkpointed) > checkpoints, ref.training_steps - updates])
    assert ours == theirs
    assert min(checkpointed) < 60 <= max(checkpointed) and ref.max_eps_before_update == 3  # both phases
    assert any(n == 0 for *_, n in ours) and any(n == 3 * 5 for *_, n in ours)  # assessments that went on


def _final_weights(first: int | None, total: int, noise_type: str, seeds=(3, 5)) -> tuple[torch.Tensor, list]:
    cfg = td7_config(**SMALL, start_steps=30, noise_type=noise_type)
    trainer = _trainer(cfg, seeds)
    if first is not None:
        trainer.run(first)
        buf = io.BytesIO()
        torch.save(trainer.state_dict(), buf)
        del trainer
        buf.seek(0)
        trainer = _trainer(cfg, seeds)
        trainer.load_state_dict(torch.load(buf, weights_only=False))
        total -= first
    trainer.run(total)
    agent = trainer.agent
    return torch.cat([getattr(agent, n).flat.flatten() for n in TD7._NETS]), [m.obs for m in trainer.members]


@pytest.mark.parametrize("noise_type", ["gaussian", "pink"])
def test_resume_from_state_dict_ends_with_bitwise_identical_weights(noise_type):
    straight, obs_a = _final_weights(None, 90, noise_type)
    resumed, obs_b = _final_weights(37, 90, noise_type)  # cut mid-episode and before/after training start
    assert torch.equal(straight, resumed) and all(np.array_equal(a, b) for a, b in zip(obs_a, obs_b))


def test_a_state_of_another_seed_list_is_refused():
    cfg = td7_config(**SMALL)
    state = _trainer(cfg, seeds=[0, 1]).state_dict()
    with pytest.raises(ValueError, match=r"seeds \[0, 1\].*\[0, 1, 2\]"):
        _trainer(cfg, seeds=[0, 1, 2]).load_state_dict(state)


def test_rejects_envs_that_do_not_fit():
    cfg = td7_config(**SMALL)
    with pytest.raises(ValueError, match="SAME_STEP"):
        Trainer([gym.make_vec("Pendulum-v1", num_envs=1, vectorization_mode="sync")], TD7(3, 1, cfg), seeds=[0])
    with pytest.raises(ValueError, match="one env and one seed per member"):
        Trainer([_pendulum()], TD7(3, 1, cfg, seeds=[0, 1]), seeds=[0, 1])
    with pytest.raises(ValueError, match="same num_envs"):
        Trainer([_pendulum(n=2), _pendulum(n=3)], TD7(3, 1, cfg, seeds=[0, 1]), seeds=[0, 1])


def test_paper_switches_together_train_end_to_end():
    cfg = td7_config(**{**SMALL, "batch_size": 1}, start_steps=16, per_group_replay=True, group_capacity=50,
                    batch_per_group=8, noise_type="pink", noise_decay=True, weight_decay=1e-7,
                    updates_per_transition=0.25)
    agent = TD7(1, 1, cfg, seeds=[0, 1], n_groups=2, total_env_steps=80)
    trainer = Trainer([_vec(lambda i: Countdown(4, env_id=i), 4) for _ in range(2)], agent, seeds=[0, 1],
                      noise_horizon=4)
    trainer.run(20)
    assert agent.env_steps.tolist() == [80, 80] and agent.noise_scale.tolist() == [0.0, 0.0]
    assert agent.training_steps.tolist() == [(80 - 16) // 4] * 2 and agent.replay.size.tolist() == [[40, 40]] * 2
    assert agent.replay._last[1].tolist() == [[0] * 8 + [1] * 8] * 2


def test_each_member_trains_as_its_seed_alone_even_when_their_bursts_differ():
    # assessments of up to 3 episodes that end early on a worse return: members train at different times
    cfg = td7_config(**SMALL, start_steps=20, max_eps_early=3)
    seeds = [1, 2, 6]
    batch = _trainer(cfg, seeds, make_env=lambda: _pendulum(1, 10))
    ev_batch = []
    batch.run(150, ev_batch.append)
    bursts = []
    for k, seed in enumerate(seeds):
        alone = _trainer(cfg, [seed], make_env=lambda: _pendulum(1, 10))
        ev_alone = []
        alone.run(150, ev_alone.append)
        mine = [e for e in ev_batch if e.member == k]
        assert _events(mine) == _events(ev_alone) and all(e.member == 0 for e in ev_alone)
        assert _returns(mine) == pytest.approx(_returns(ev_alone), rel=1e-5, abs=1e-4)  # float32 rounding of K vs 1
        torch.testing.assert_close(_weights(batch.agent.export_modules(k, use_checkpoint=False)),
                                   _weights(alone.agent.export_modules(0, use_checkpoint=False)), rtol=1e-4, atol=1e-5)
        bursts.append([e.env_steps for e in mine if isinstance(e, Trained)])
    assert len({tuple(b) for b in bursts}) > 1  # the members' bursts came at different steps


def test_members_have_their_own_seeds_and_counters():
    trainer = _trainer(td7_config(**SMALL, start_steps=30), seeds=[0, 1])
    events = []
    trainer.run(80, events.append)
    ends = [[e.episode_return for e in events if isinstance(e, EpisodeEnd) and e.member == k] for k in (0, 1)]
    assert len(ends[0]) == len(ends[1]) == 2 * (80 // 25) and ends[0] != ends[1]
    assert trainer.env_steps == 160 and trainer.agent.env_steps.tolist() == [160, 160]
    assert not torch.equal(_weights(trainer.agent.export_modules(0)), _weights(trainer.agent.export_modules(1)))


class ConstantTeacher:
    """A teacher that always wants ``value`` (and counts its calls)."""

    def __init__(self, value: float):
        self.value, self.calls = value, 0

    def act(self, obs, env):
        self.calls += 1
        assert env is not None
        return np.full((obs.shape[0], 1), self.value)


def test_a_teacher_acts_in_the_warm_up_and_labels_every_transition():
    cfg = td7_config(**SMALL, start_steps=8, demo_noise=0.0, bc_weight=1.0, updates_per_transition=0.0)
    envs = [_pendulum()]
    teacher = ConstantTeacher(0.5)
    trainer = Trainer(envs, TD7(3, 1, cfg, seeds=(0,)), seeds=(0,), teachers=[teacher])
    trainer.run(8)  # 16 transitions: the first 8 acted by the teacher, then the agent
    replay = trainer.agent.replay
    n = int(replay.size[0, 0])
    assert n == 16 and teacher.calls == 8
    np.testing.assert_array_equal(replay.teacher[0, 0, :n].numpy(), 0.5)
    np.testing.assert_array_equal(replay.action[0, 0, :8].numpy(), 0.5)  # the warm-up: the teacher's actions
    assert not np.allclose(replay.action[0, 0, 8:n].numpy(), 0.5)  # then the agent's own


def test_behaviour_cloning_pulls_the_actor_to_the_teacher_and_its_weight_anneals():
    def final_action(bc_weight):
        cfg = td7_config(**SMALL, lr=1e-3, start_steps=50, bc_weight=bc_weight, bc_anneal_steps=0, updates_per_transition=1.0,
                        use_checkpoints=False)
        trainer = Trainer([_pendulum()], TD7(3, 1, cfg, seeds=(0,)), seeds=(0,),
                          teachers=[ConstantTeacher(-0.8)] if bc_weight else None)
        trainer.run(200)
        obs = np.random.default_rng(0).normal(size=(1, 64, 3))
        return float(trainer.agent.act(obs).mean())
    assert abs(final_action(50.0) + 0.8) < 0.1 < abs(final_action(0.0) + 0.8)
    agent = TD7(3, 1, td7_config(**SMALL, bc_weight=2.0, bc_anneal_steps=100, bc_floor=0.25), seeds=(0, 1))
    agent.env_steps[:] = [0, 50]
    np.testing.assert_allclose(agent.bc_lambda, [2.0, 1.25])
    agent.env_steps[:] = [100, 1000]
    np.testing.assert_allclose(agent.bc_lambda, [0.5, 0.5])


def test_cloning_a_teacher_needs_one():
    with pytest.raises(ValueError, match="needs teachers"):
        Trainer([_pendulum()], TD7(3, 1, td7_config(**SMALL, bc_weight=1.0), seeds=(0,)), seeds=(0,))
