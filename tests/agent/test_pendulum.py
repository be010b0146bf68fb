"""End to end: TD7 (its checkpoint policy, exported) solves Pendulum-v1 within 15,000 environment steps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode

from tests.shipped import td7_config
from pipeline.agent import TD7, TD7Config, Trainer

# Small networks for CI speed; 4 envs and 4-episode assessments so that one lucky start
# (Pendulum's return depends strongly on the initial angle) cannot lock in a poor checkpoint.
CFG = td7_config(zs_dim=64, encoder_hidden=64, critic_hidden=64, actor_hidden=64, batch_size=64,
                start_steps=1000, max_eps_early=4)


def _pendulum(n: int) -> gym.vector.VectorEnv:
    return gym.make_vec("Pendulum-v1", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})


def evaluate(policy: torch.nn.Module, env: gym.vector.VectorEnv, episodes: int, seed: int) -> np.ndarray:
    """Returns of the first ``episodes`` episodes to finish with ``policy`` (no noise)."""
    space = env.single_action_space
    obs, _ = env.reset(seed=seed)
    ret, returns = np.zeros(env.num_envs), []
    while len(returns) < episodes:
        with torch.no_grad():
            action = policy(torch.as_tensor(obs, dtype=torch.float32)).numpy().astype(np.float64)
        obs, reward, terminated, truncated, _ = env.step((space.low + (action + 1.0) * 0.5 * (space.high - space.low)))
        ret += reward
        for i in np.flatnonzero(np.logical_or(terminated, truncated)):
            returns.append(float(ret[i]))
            ret[i] = 0.0
    return np.asarray(returns[:episodes])


@pytest.mark.slow
def test_td7_reaches_minus_250_on_pendulum_within_15000_steps():
    torch.set_num_threads(1)
    agent = TD7(3, 1, CFG, seeds=[0])
    trainer = Trainer([_pendulum(4)], agent, seeds=[0])
    history = []
    while trainer.env_steps < 15_000:
        trainer.run(500)  # 2000 transitions
        policy = agent.export_modules(0, use_checkpoint=True)["policy"]
        score = float(evaluate(policy, _pendulum(5), episodes=10, seed=1234).mean())
        history.append((trainer.env_steps, round(score, 1)))
        if score >= -250.0:
            break
    assert history[-1][1] >= -250.0, f"mean evaluation return (checkpoint policy) by env steps: {history}"
