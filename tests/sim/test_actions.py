"""Action maps: one interface for force, torque and residual actions; the shadow baseline of a residual."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.actions import CableForces, JointTorques, Residual, ShadowBaseline
from pipeline.sim.baselines import make_controller
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(40,))
    return load_references([path])  # 4 recordings of 40 samples: 39-step episodes


@pytest.mark.parametrize("env_cfg, kind, size", [({}, CableForces, 7), ({"action": "torque"}, JointTorques, 7),
                                                 ({"residual": "baseline"}, Residual, 7)])
def test_each_action_mode_is_one_map_from_the_action_to_a_cable_command(refs, env_cfg, kind, size):
    env = make_vector_env(refs, {"env": env_cfg}, 3, case="SAA-EFE")
    assert isinstance(env.actions, kind) and env.single_action_space.shape == (env.actions.size,) == (size,)
    env.reset(seed=1)
    command = env.actions.command(np.full((3, size), 0.3, np.float32), env)
    assert command.shape == (3, env.n_cables) and np.all(np.isfinite(command))


@pytest.mark.parametrize("base, mode", [("classical", "sensor"), ("predictive", "paper")])
def test_a_zero_residual_reproduces_its_shadow_baseline_exactly(refs, base, mode):
    cfg = {"observation": {"mode": mode}}
    plain = make_vector_env(refs, {"env": cfg}, 2, case="SAA-EFE")
    ctrl = make_controller(base, plain)
    residual = make_vector_env(refs, {"env": {**cfg, "residual": base}}, 2, case="SAA-EFE")
    assert isinstance(residual.actions.base, ShadowBaseline) and residual.actions.base.name == base
    obs, _ = plain.reset(seed=2)
    residual.reset(seed=2)
    peak = 0.0
    for _ in range(45):  # across the autoreset at step 39: the shadow restarts with the episode
        obs, _, _, _, info = plain.step(ctrl.act(obs, plain))
        _, _, _, _, info_r = residual.step(np.zeros((2, 7), np.float32))
        np.testing.assert_array_equal(info_r["forces"], info["forces"])
        peak = max(peak, info["forces"].max())
    assert peak > 0.0  # the baseline acted
