"""The relative reward: each case against its own tremor; it ranks controllers as the evaluation does."""

from __future__ import annotations

import numpy as np
import pytest

from bench.reward import audit_point
from tests.shipped import shipped_config
from pipeline.config import load_params
from pipeline.evaluate.config import EvaluateConfig
from pipeline.sim.env_config import sim_parts
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.reward import RELATIVE_TERMS, RelativeReward, RelativeRewardConfig, RewardConfig
from pipeline.sim.vector_env import make_vector_env

EFE_MASK = np.array([0, 0, 0, 1, 0, 0, 0], bool)
F_MAX = np.array([20.0, 40, 40, 40, 40, 40, 40])


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(240,))
    return load_references([path])


def _reward(n=1, cfg=None):
    return RelativeReward(cfg or shipped_config(RelativeRewardConfig), n, 0.025, F_MAX, EFE_MASK)


def _tremor_episode(steps=400, f=5.0, amp=0.03):
    t = np.arange(steps) * 0.025
    dev = np.zeros((1, steps, 7))
    dev[0, :, 3] = amp * np.sin(2 * np.pi * f * t)
    return dev


def _episode_terms(reward, deviation, scale=1.0):
    zeros = np.zeros((1, 7))
    rows = [reward.compute(scale * deviation[:, t], zeros, zeros, zeros, zeros, zeros)[1]
            for t in range(deviation.shape[1])]
    return np.concatenate(rows)  # [T, 5]


def test_the_free_arm_earns_nothing_on_average_and_a_still_arm_earns_one_per_step():
    dev = _tremor_episode()
    reward = _reward()
    reward.reset(np.array([0]), dev, np.ones((1, dev.shape[1], 7)), np.array([dev.shape[1]]))
    free = _episode_terms(reward, dev)[:, 0]
    assert abs(free.mean()) < 1e-3  # the episode mean of 1 − y²/σ² on the twin itself
    reward.reset(np.array([0]), dev, np.ones((1, dev.shape[1], 7)), np.array([dev.shape[1]]))
    np.testing.assert_array_equal(_episode_terms(reward, dev, scale=0.0)[:, 0], 1.0)


def test_suppression_is_the_share_of_tremor_band_power_removed_and_amplification_is_bounded():
    dev = _tremor_episode()
    for scale, expected in ((0.5, 0.75), (0.1, 0.99)):  # half the amplitude: a quarter of the power
        reward = _reward()
        reward.reset(np.array([0]), dev, np.ones((1, dev.shape[1], 7)), np.array([dev.shape[1]]))
        assert _episode_terms(reward, dev, scale)[:, 0].mean() == pytest.approx(expected, abs=0.02)
    reward = _reward()
    reward.reset(np.array([0]), dev, np.ones((1, dev.shape[1], 7)), np.array([dev.shape[1]]))
    worse = _episode_terms(reward, dev, scale=10.0)[:, 0]
    assert worse.min() == -shipped_config(RelativeRewardConfig).suppression_clip and worse.mean() < -1.0


def test_slow_deviation_costs_and_forces_cost():
    reward = _reward()
    z = np.zeros((1, 7))
    slow = z.copy()
    slow[0, 0] = np.deg2rad(15.0)
    _, terms = reward.compute(z, slow, z, np.full((1, 7), 20.0), z, z)
    t = dict(zip(RELATIVE_TERMS, terms[0]))
    assert t["drift"] == pytest.approx(-(15.0 / shipped_config(RelativeRewardConfig).drift_scale_deg) ** 2)
    assert t["force"] < 0 and t["smooth"] < 0


def test_zero_force_in_the_environment_earns_nothing_but_the_free_arms_slow_deviation(refs):
    env = make_vector_env(refs, {}, len(refs), ranges="test", case="SFE", assignment="fixed")
    assert env.config.reward.form == "relative"
    env.reset(seed=0)
    rows = []
    for _ in range(239):
        _, r, _, truncated, info = env.step(-np.ones((env.num_envs, 7), np.float32))
        rows.append({k: v.copy() for k, v in info["reward_terms"].items()})
    suppression = np.array([r["suppression"] for r in rows])
    assert abs(suppression.mean()) < 0.02  # the twin's own tremor: 0 on average
    assert all(np.all(r[t] == 0.0) for r in rows for t in ("unwanted", "force", "smooth"))
    np.testing.assert_array_equal(info["deviation"], info["deviation_free"])


def test_paper_form_keeps_its_six_terms(refs):
    env = make_vector_env(refs, {"env": {"reward": {"form": "paper"}}}, 1)
    env.reset(seed=0)
    assert set(env.step(np.zeros((1, 7), np.float32))[4]["reward_terms"]) == {"axis", "smooth", "torque", "force",
                                                                             "unwanted", "drift"}
    with pytest.raises(ValueError, match="reward.form must be one of"):
        shipped_config(RewardConfig, form="other")


@pytest.fixture(scope="module")
def short_refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("short"), movements=["shoulder_flexion", "elbow_flexion"],
                                  takes=1, n_steps=(200,))
    return load_references([path])


@pytest.mark.parametrize("case", ["SFE", "SAA", "SEIR", "EFE"])
def test_the_reward_ranks_oracle_over_classical_over_zero_force_on_every_single_axis(short_refs, case):
    sim, cfg = sim_parts(load_params()["sim"]), shipped_config(EvaluateConfig)  # the project's configuration (the cuff layout)
    reward = {name: audit_point(short_refs, sim, case, name, cfg, seeds=1)["reward"] for name in ("none", "classical", "oracle")}
    assert reward["oracle"] > reward["classical"] > reward["none"], reward
