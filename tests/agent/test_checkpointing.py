"""TD7 checkpoint assessment: the checkpoint is the policy with the best minimum return."""

from __future__ import annotations

import math

import pytest

from pipeline.agent.checkpointing import CheckpointAssessor


def test_one_episode_assessments_keep_the_best_and_skip_worse_policies():
    a = CheckpointAssessor(max_eps_early=1)
    d = a.episode_end(-500.0)
    assert d.checkpoint and d.train and a.best_min_return == -500.0
    d = a.episode_end(-800.0)  # worse: train on, keep the old checkpoint
    assert not d.checkpoint and d.train and a.best_min_return == -500.0
    d = a.episode_end(-300.0)
    assert d.checkpoint and a.best_min_return == -300.0 and a.checkpoints == 2


def test_a_policy_is_judged_by_the_minimum_over_its_assessment():
    a = CheckpointAssessor(max_eps_early=3)
    assert a.episode_end(10.0).checkpoint is False and a.episode_end(12.0).train is False
    d = a.episode_end(8.0)
    assert d.checkpoint and a.best_min_return == 8.0
    # next policy: first two episodes high, third below 8 → assessment fails at once
    assert not a.episode_end(20.0).train and not a.episode_end(30.0).train
    d = a.episode_end(7.0)
    assert d.train and not d.checkpoint and a.best_min_return == 8.0
    # a policy failing in its first episode ends the assessment early
    d = a.episode_end(1.0)
    assert d.train and not d.checkpoint and a.eps_since_update == 0 and a.min_return == math.inf


def test_late_phase_lengthens_assessments_and_reweights_the_best_once():
    a = CheckpointAssessor(reset_weight=0.9, steps_before_checkpointing=100, max_eps_early=1, max_eps_late=20)
    a.episode_end(50.0)
    a.before_update(99)
    assert not a.late and a.max_eps == 1
    a.before_update(100)
    a.before_update(101)
    assert a.late and a.max_eps == 20 and a.best_min_return == pytest.approx(45.0)


def test_state_roundtrip():
    a = CheckpointAssessor(max_eps_early=2)
    a.episode_end(3.0)
    b = CheckpointAssessor(max_eps_early=2)
    b.load_state_dict(a.state_dict())
    assert b == a
