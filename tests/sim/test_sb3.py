"""Stable-Baselines3 trains on both environments: TremorExo-v0 through SB3's make_vec_env, and the
batched env through ``pipeline.sim.sb3.SB3VecEnv`` (skipped where stable-baselines3 is absent)."""

from __future__ import annotations

import numpy as np
import pytest

sb3 = pytest.importorskip("stable_baselines3")

import torch  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

import pipeline.sim  # noqa: E402, F401  (registers TremorExo-v0)
from pipeline.sim.references import make_reference_parquet  # noqa: E402
from pipeline.sim.sb3 import SB3VecEnv, split_info  # noqa: E402
from pipeline.sim.vector_env import make_vector_env  # noqa: E402
from pipeline.sim.reward import RELATIVE_TERMS

STEPS = 29  # steps of an episode: recordings of 30 samples
#: A small, quick SAC: a few hundred environment steps, gradient steps after the first 200.
SAC_KW = dict(learning_starts=200, batch_size=32, buffer_size=1_000, policy_kwargs={"net_arch": [32, 32]}, seed=0,
              device="cpu")


@pytest.fixture(scope="module")
def ref_path(tmp_path_factory):
    return make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(STEPS + 1,))


@pytest.fixture(autouse=True)
def one_torch_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_sac_trains_on_tremor_exo_v0_through_make_vec_env(ref_path):
    venv = make_vec_env("TremorExo-v0", n_envs=1, seed=0, env_kwargs={"references": [ref_path], "case": "SAA-EFE"})
    model = sb3.SAC("MlpPolicy", venv, **SAC_KW).learn(total_timesteps=300)
    episodes = list(model.ep_info_buffer)  # SB3's Monitor: info["episode"] = {"r", "l", "t"}
    assert len(episodes) == 300 // STEPS and all(e["l"] == STEPS for e in episodes)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300 and model._n_updates == 100
    venv.close()


def test_sac_trains_on_the_vector_env_through_the_adapter(ref_path):
    venv = VecMonitor(SB3VecEnv(make_vector_env([ref_path], None, num_envs=4, seed=0)))
    model = sb3.SAC("MlpPolicy", venv, **SAC_KW).learn(total_timesteps=400)
    episodes = list(model.ep_info_buffer)
    assert len(episodes) == 4 * (400 // (4 * STEPS)) and all(e["l"] == STEPS for e in episodes)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 7) and np.all(np.abs(action) <= 1)
    venv.close()


def test_adapter_reports_sb3_step_semantics_and_seeds_the_batch(ref_path):
    core = make_vector_env([ref_path], None, num_envs=2, seed=0)
    venv = SB3VecEnv(core)
    venv.seed(7)
    first = venv.reset()
    assert venv.reset_infos[1]["episode_index"] == 0 and core.seed_value == 7
    actions = np.zeros((2, 7), np.float32)
    for k in range(STEPS):
        obs, rewards, dones, infos = venv.step(actions)
        assert rewards.dtype == np.float32 and dones.shape == (2,) and len(infos) == 2
        assert set(infos[0]["reward_terms"]) == set(RELATIVE_TERMS)
        assert dones.all() == (k == STEPS - 1) and ("terminal_observation" in infos[0]) == (k == STEPS - 1)
    assert all(i["TimeLimit.truncated"] for i in infos) and infos[1]["episode_index"] == 0
    assert not np.allclose(infos[0]["terminal_observation"], obs[0])  # obs is the next episode's first
    venv.seed(7)
    np.testing.assert_array_equal(venv.reset(), first)
    assert venv.get_attr("num_envs") == [2, 2] and venv.env_is_wrapped(VecMonitor) == [False, False]


def test_sb3_env_checker_passes_on_tremor_exo_v0(ref_path):
    import gymnasium as gym
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make("TremorExo-v0", references=[ref_path]).unwrapped, warn=True)


def test_split_info_honours_gymnasium_masks():
    info = {"a": np.array([1.0, 2.0]), "b": {"x": np.array([3, 4])}, "c": np.array([5, 6]), "_c": np.array([False, True])}
    assert split_info(info, 2) == [{"a": 1.0, "b": {"x": 3}}, {"a": 2.0, "b": {"x": 4}, "c": 6}]


@pytest.mark.parametrize("mode", ["NextStep", "Disabled"])
def test_adapter_refuses_other_autoreset_modes(ref_path, mode):
    with pytest.raises(ValueError, match="SAME_STEP"):
        SB3VecEnv(make_vector_env([ref_path], None, num_envs=1, autoreset_mode=mode))
