"""A teacher labels transitions in the policy's action space, whatever the action mode."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.baselines import OracleController
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env
from pipeline.train.run import make_teacher


def test_the_teacher_speaks_the_policys_actions(tmp_path):
    refs = load_references([make_reference_parquet(tmp_path, takes=1, n_steps=(40,))])
    forces = make_vector_env(refs, {"env": {}}, 2, case="EFE")
    assert isinstance(make_teacher("oracle", forces), OracleController)  # cable commands: the baseline itself

    torques = make_vector_env(refs, {"env": {"action": "torque"}}, 2, case="EFE")
    obs, _ = torques.reset(seed=3)
    for _ in range(5):
        obs, *_ = torques.step(np.zeros((2, 7), np.float32))
    teacher = make_teacher("oracle", torques)
    label = teacher.act(obs, torques)
    command = OracleController().act(obs, torques)
    np.testing.assert_array_equal(label, torques.actions.policy_action(command, torques))
    assert np.abs(label[:, 3]).max() > 0 and np.all(label[:, [0, 1, 2, 4, 5, 6]] == 0)  # EFE torque only


def test_no_teacher_labels_a_residual_even_past_the_config_check(tmp_path):
    refs = load_references([make_reference_parquet(tmp_path, takes=1, n_steps=(40,))])
    env = make_vector_env(refs, {"env": {"residual": "baseline", "observation": {"mode": "paper"}}}, 2, case="EFE")
    obs, _ = env.reset(seed=3)
    with pytest.raises(NotImplementedError, match="shadow baseline"):
        make_teacher("oracle", env).act(obs, env)
