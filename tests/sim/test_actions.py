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


def test_a_cable_command_maps_back_to_the_policy_action_that_asks_for_it(refs):
    """``policy_action`` inverts ``command``: the identity for cable forces; for joint torques, the
    nominal torque of the allocated forces, which is the torque asked for where it is feasible."""
    forces = make_vector_env(refs, {"env": {}}, 3, case="SAA-EFE")
    forces.reset(seed=1)
    command = np.linspace(-1.0, 1.0, 21).reshape(3, 7).astype(np.float32)
    np.testing.assert_array_equal(forces.actions.policy_action(command, forces), command)

    env = make_vector_env(refs, {"env": {"action": "torque"}}, 3, case="SAA-EFE")
    env.reset(seed=1)
    wanted = np.zeros((3, 7), np.float32)
    wanted[:, [1, 3]] = [[0.05, -0.05], [-0.05, 0.05], [0.05, 0.05]]  # SAA, EFE: small torques, feasible
    back = env.actions.policy_action(env.actions.command(wanted, env), env)
    np.testing.assert_allclose(back[:, [1, 3]], wanted[:, [1, 3]], atol=0.01)
    assert np.all(back[:, [0, 2, 4, 5, 6]] == 0.0)  # off the tremor axes the action is ignored, and 0


def test_no_teacher_can_label_a_residual_action(refs):
    env = make_vector_env(refs, {"env": {"residual": "baseline"}}, 2, case="SAA-EFE")
    env.reset(seed=1)
    with pytest.raises(NotImplementedError, match="shadow baseline"):
        env.actions.policy_action(np.zeros((2, 7), np.float32), env)
