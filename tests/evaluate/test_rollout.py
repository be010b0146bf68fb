"""Paired rollouts: every controller meets the same tremor; the TorchScript wrapper; config."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.shipped import shipped_config
from pipeline.config import compose, typed
from pipeline.errors import ConfigError
from pipeline.evaluate import rollout
from pipeline.evaluate.config import EvaluateConfig
from pipeline.evaluate.controllers import ModelError, TorchScriptController, model_path
from pipeline.evaluate.run import build_controller, sim_for

ROOT = Path(__file__).resolve().parents[2]


def _episodes(name, references, project, sim, episodes=1, case="EFE"):
    cfg = shipped_config(EvaluateConfig)
    env = rollout.make_env(references, sim_for(name, sim), case, cfg)
    try:
        ctrl = build_controller(name, env, case, project / "models", train_seed=0 if name == "td7" else None)
        return [ep for e in range(episodes) for ep in rollout.run_round(env, ctrl, cfg.seed + e, name, case, e, references)]
    finally:
        env.close()


@pytest.fixture(scope="module")
def runs(project, references, sim):
    return {name: _episodes(name, references, project, sim) for name in ("none", "oracle", "classical", "predictive", "td7")}


def test_every_controller_meets_the_same_tremor_and_free_twin(runs, references):
    base = runs["none"]
    assert [e.recording for e in base] == [r.name for r in references]
    for name, eps in runs.items():
        for a, b in zip(eps, base):
            assert a.recording == b.recording and a.steps == b.steps == len(references[0].q_ref) - 1
            np.testing.assert_array_equal(a.tremor_torque, b.tremor_torque)
            np.testing.assert_allclose(a.deviation_free, b.deviation_free)
            np.testing.assert_allclose(a.hand_pos_free, b.hand_pos_free)


def test_zero_force_leaves_the_arm_on_its_free_twin(runs):
    for ep in runs["none"]:
        np.testing.assert_allclose(ep.deviation, ep.deviation_free, atol=1e-12)
        assert np.all(ep.forces == 0.0)


def test_the_oracle_and_predictive_change_the_trajectory_the_tremor_stays(runs):
    for a, b in [*zip(runs["oracle"], runs["none"]), *zip(runs["predictive"], runs["none"])]:
        assert np.abs(a.deviation - b.deviation).max() > 1e-4
        assert np.any(a.forces > 0)


def test_a_second_episode_draws_another_tremor(project, references, sim):
    eps = _episodes("none", references, project, sim, episodes=2)
    first, second = eps[: len(references)], eps[len(references):]
    assert not np.allclose(first[0].tremor_torque, second[0].tremor_torque)


def test_hand_reference_is_the_hand_on_the_reference_pose(runs):
    ep = runs["none"][0]
    free = np.linalg.norm(ep.hand_pos_free - ep.hand_ref, axis=1)
    assert free.max() < 0.2 and free.max() > 0.0  # tremor moves the hand by millimetres–centimetres


def test_torchscript_controller_maps_newtons_to_actions(project, references, sim):
    env = rollout.make_env(references, sim_for("td7", sim), "EFE", shipped_config(EvaluateConfig))
    ctrl = TorchScriptController(model_path(project / "models", "EFE", 0), env.single_observation_space.shape[0], env.f_max)
    obs, _ = env.reset(seed=1)
    actions = ctrl.act(obs, env)
    assert actions.shape == (len(references), 7) and np.all(np.abs(actions) <= 1.0)
    forces = ctrl.module(__import__("torch").as_tensor(obs)).numpy()
    np.testing.assert_allclose(env.forces(actions), forces, rtol=1e-5, atol=1e-4)
    env.close()


def test_model_with_another_observation_size_is_a_clear_error(project):
    with pytest.raises(ModelError, match="expects observations of size"):
        TorchScriptController(model_path(project / "models", "EFE", 0), 12, np.full(7, 40.0))


def test_missing_model_is_a_clear_error(project):
    with pytest.raises(ModelError, match="no trained controller for case 'SAA', training seed 0"):
        model_path(project / "models", "SAA", 0)
    with pytest.raises(ModelError, match=r"models/EFE/seed_7/controller.pt"):
        model_path(project / "models", "EFE", 7)


def test_corrupt_model_is_a_clear_error(tmp_path):
    (tmp_path / "EFE" / "seed_0").mkdir(parents=True)
    (tmp_path / "EFE" / "seed_0" / "controller.pt").write_bytes(b"not a model")
    with pytest.raises(ModelError, match="cannot load TorchScript controller"):
        TorchScriptController(model_path(tmp_path, "EFE", 0), 80, np.full(7, 40.0))


def test_unknown_keys_and_unknown_controllers_fail():
    with pytest.raises(ConfigError, match="episodes_per_recordin"):
        typed(EvaluateConfig, {"episodes_per_recordin": 3})
    with pytest.raises(ConfigError, match="controllers"):
        shipped_config(EvaluateConfig, controllers=["td7", "pid"])


def test_experiment_paper_evaluates_100_episodes_on_all_15_cases():
    params = compose(["experiment=paper_full"])
    assert typed(EvaluateConfig, params["evaluate"]).episodes_per_recording == 100
    assert len(params["cases"]) == 15


def _with_torque_actions(sim):
    import dataclasses

    return dataclasses.replace(sim, env=dataclasses.replace(sim.env, action="torque"))


def test_a_joint_torque_model_outputs_torques_and_is_refused_by_a_force_env(tmp_path, references, sim):
    import torch

    from .dummy import _Actor, _Encoder
    from pipeline.sim.vector_env import make_vector_env

    torque_sim = _with_torque_actions(sim)
    env = make_vector_env(references, torque_sim, case="EFE")
    obs_dim = env.single_observation_space.shape[0]
    from pipeline.train.export import write_model_dir

    out = write_model_dir(tmp_path / "EFE" / "seed_0", {"encoder": _Encoder(obs_dim, 8), "actor": _Actor(obs_dim, 8, 7)},
                          env, {"case": "EFE", "axes": "EFE"})
    ctrl = TorchScriptController(out / "controller.pt", obs_dim, env.f_max, "torque")
    assert ctrl.meta["action"] == "torque" and ctrl.meta["torque_scale_Nm"] == [0, 0, 0, 5.0, 0, 0, 0]
    assert ctrl.meta["output"].startswith("joint torques") and "residual" not in ctrl.meta
    assert ctrl.meta["axis_balance"] == torque_sim.env.axis_balance
    obs, _ = env.reset(seed=1)
    torques = ctrl.module(torch.as_tensor(obs)).numpy()
    assert np.all(torques[:, [0, 1, 2, 4, 5, 6]] == 0) and np.all(np.abs(torques[:, 3]) <= 5.0)
    np.testing.assert_allclose(ctrl.act(obs, env)[:, 3], torques[:, 3] / 5.0, rtol=1e-6)
    with pytest.raises(ModelError, match="outputs torque actions, the environment takes force actions"):
        TorchScriptController(out / "controller.pt", obs_dim, env.f_max, "force")


def test_the_baselines_command_forces_beside_a_joint_torque_policy(sim):
    torque_sim = _with_torque_actions(sim)
    assert sim_for("td7", torque_sim).env.action == "torque"
    assert {sim_for(name, torque_sim).env.action for name in ("none", "oracle", "classical")} == {"force"}


def test_a_residual_model_names_its_baseline_and_the_baselines_run_alone(tmp_path, references, sim):
    import dataclasses

    from .dummy import _Actor, _Encoder
    from pipeline.sim.vector_env import make_vector_env
    from pipeline.train.export import write_model_dir

    residual_sim = dataclasses.replace(sim, env=dataclasses.replace(sim.env, residual="predictive", residual_scale=0.3))
    env = make_vector_env(references, residual_sim, case="EFE")
    obs_dim = env.single_observation_space.shape[0]
    out = write_model_dir(tmp_path / "EFE" / "seed_0", {"encoder": _Encoder(obs_dim, 8), "actor": _Actor(obs_dim, 8, 7)},
                          env, {"case": "EFE", "axes": "EFE"})
    ctrl = TorchScriptController(out / "controller.pt", obs_dim, env.f_max, "force", "predictive")
    assert ctrl.meta["residual"] == "predictive" and ctrl.meta["residual_scale"] == 0.3
    assert ctrl.meta["axis_balance"] == sim.env.axis_balance  # the base's allocation
    assert "residual_tremor_ref_Nm" not in ctrl.meta
    per_tremor = dataclasses.replace(sim, env=dataclasses.replace(residual_sim.env, residual_tremor_ref=20.0))
    env = make_vector_env(references, per_tremor, case="EFE")
    out = write_model_dir(tmp_path / "per_tremor", {"encoder": _Encoder(obs_dim, 8), "actor": _Actor(obs_dim, 8, 7)},
                          env, {"case": "EFE", "axes": "EFE"})
    meta = TorchScriptController(out / "controller.pt", obs_dim, env.f_max, "force", "predictive").meta
    assert meta["residual_tremor_ref_Nm"] == 20.0  # the command's ρ is this case's: 0.3 × EFE's peak / 20 N·m
    efe_peak = float(env.tremor.max_torque[3] * env.tremor.axis_scale[3])
    assert meta["residual_scale"] == pytest.approx(0.3 * efe_peak / 20.0)
    assert meta["residual_scale"] != 0.3  # not the config's residual_scale
    with pytest.raises(ModelError, match="residual on the 'predictive' baseline, the environment's is 'none'"):
        TorchScriptController(out / "controller.pt", obs_dim, env.f_max, "force")
    assert sim_for("td7", residual_sim).env.residual == "predictive"
    assert {sim_for(name, residual_sim).env.residual for name in ("none", "oracle", "classical", "predictive")} == {"none"}
    sensor_sim = dataclasses.replace(sim, env=dataclasses.replace(
        sim.env, observation=dataclasses.replace(sim.env.observation, mode="sensor")))
    assert sim_for("predictive", sensor_sim).env.observation.mode == "paper"  # beside a sensor-mode TD7 too
