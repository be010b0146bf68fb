"""End to end: TD7 (its checkpoint policy) solves Pendulum-v1 within 15,000 environment steps."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch
from gymnasium.vector import AutoresetMode

from pipeline.agent import TD7, TD7Config, Trainer, evaluate

# Small networks for CI speed; 4 envs and 4-episode assessments so that one lucky start
# (Pendulum's return depends strongly on the initial angle) cannot lock in a poor checkpoint.
CFG = TD7Config(zs_dim=64, encoder_hidden=64, critic_hidden=64, actor_hidden=64, batch_size=64,
                start_steps=1000, max_eps_early=4)


def _pendulum(n: int) -> gym.vector.VectorEnv:
    return gym.make_vec("Pendulum-v1", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})


@pytest.mark.slow
def test_td7_reaches_minus_250_on_pendulum_within_15000_steps():
    torch.set_num_threads(1)
    agent = TD7(3, 1, CFG, seed=0)
    trainer = Trainer(_pendulum(4), agent, seed=0)
    history = []
    while trainer.env_steps < 15_000:
        trainer.run(500)  # 2000 transitions
        score = float(evaluate(agent, _pendulum(5), episodes=10, seed=1234, use_checkpoint=True).mean())
        history.append((trainer.env_steps, round(score, 1)))
        if score >= -250.0:
            break
    assert history[-1][1] >= -250.0, f"mean evaluation return (checkpoint policy) by env steps: {history}"
