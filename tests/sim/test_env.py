"""TremorExo-v0: the single gymnasium env on the batched core (N = 1)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import pipeline.sim  # noqa: F401  (registers TremorExo-v0)
from pipeline.sim.references import make_reference_parquet
from pipeline.sim.reward import RELATIVE_TERMS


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
            assert isinstance(r, float) and set(info["reward_terms"]) == set(RELATIVE_TERMS)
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


@pytest.mark.parametrize("mode", ["paper", "sensor"])
def test_step_is_env_0_of_the_batched_core(ref_path, mode):
    from pipeline.sim.env import _first
    from pipeline.sim.vector_env import make_vector_env

    sim = {"env": {"observation": {"mode": mode}}}
    env = gym.make("TremorExo-v0", references=[ref_path], sim_cfg=sim, case="SAA-EFE", seed=3)
    core = make_vector_env([ref_path], sim, 1, "train", 3, "SAA-EFE", autoreset_mode="Disabled")
    obs, info = env.reset(seed=1)
    core_obs, core_info = core.reset(seed=1)
    np.testing.assert_array_equal(obs, core_obs[0])
    assert info.keys() == core_info.keys() and info["episode_index"] == 0
    rng = np.random.default_rng(0)
    for _ in range(35):  # into the second episode (29 steps each)
        a = rng.uniform(-1, 1, 7).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        c_obs, c_r, c_term, c_trunc, c_info = core.advance(a[None])
        np.testing.assert_array_equal(obs, c_obs[0])
        assert (r, term, trunc) == (c_r[0], c_term[0], c_trunc[0]) and isinstance(r, float)
        expected = _first(c_info)
        assert info.keys() == expected.keys()
        for key, value in expected.items():
            assert type(info[key]) is type(value), key
            np.testing.assert_array_equal(info[key] if key != "reward_terms" else list(info[key].values()),
                                          value if key != "reward_terms" else list(value.values()), err_msg=key)
        if term or trunc:
            env.reset()
            core.reset_envs(np.arange(1))
