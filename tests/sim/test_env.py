"""TremorExo-v0: the single gymnasium env on the batched core (N = 1)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pipeline.sim  # noqa: F401  (registers TremorExo-v0)
from pipeline.sim.references import make_reference_parquet


@pytest.fixture(scope="module")
def ref_path(tmp_path_factory):
    return make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(30,))


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_make_and_env_checker(ref_path):
    env = gym.make("TremorExo-v0", references=[ref_path], case="SAA-EFE")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["tremor_mask"].tolist() == [0, 1, 0, 1, 0, 0, 0]


def test_episode_follows_the_recording_to_its_end_and_reset_seed_repeats_it(ref_path):
    env = gym.make("TremorExo-v0", references=[ref_path], assignment="fixed", ranges="test")
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=5)
        steps, tremor, done = 0, [], False
        while not done:
            obs, r, term, trunc, info = env.step(env.action_space.sample() * 0.0)
            tremor.append(info["tremor_torque"])
            steps += 1
            done = term or trunc
            assert isinstance(r, float) and set(info["reward_terms"]) == {"axis", "torque", "force", "smooth", "unwanted"}
        assert trunc and not term and steps == 29 and info["step"] == 28
        runs.append(np.array(tremor))
    np.testing.assert_array_equal(runs[0], runs[1])
    env.reset()  # the next episode, without a seed: a new tremor
    _, _, _, _, info = env.step(np.zeros(7, np.float32))
    assert not np.allclose(info["tremor_torque"], runs[0][0])


def test_sensor_mode_and_privileged_inputs(ref_path):
    env = gym.make("TremorExo-v0", references=[ref_path], sim_cfg={"env": {"observation": {"mode": "sensor"}}})
    obs, _ = env.reset(seed=1)
    layout = env.unwrapped.observation_layout()
    assert len(layout) == obs.shape[0] and layout[0] == "angle[t].SFE"
    priv = env.unwrapped.privileged()
    assert priv["torque_matrix"].shape == (7, 7) and priv["tremor_torque"].shape == (7,)


def test_render_returns_an_rgb_frame(ref_path):
    pytest.importorskip("pipeline.sim.bullet")
    env = gym.make("TremorExo-v0", references=[ref_path], render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.ones(7, np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
