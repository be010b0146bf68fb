"""The batched environment: physics carried across steps, paired seeding, autoreset, info, layouts."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from pipeline.config import shipped
from tests.shipped import shipped_config, sim_changed
from pipeline.errors import ConfigError
from pipeline.sim.env_config import EnvConfig, SimParts, sim_parts
from pipeline.sim.observation import ObservationConfig
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env
from pipeline.sim.reward import RewardConfig

EFE = 3


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(40,))
    return load_references([path])  # 4 recordings of 40 samples: 39-step episodes


def _env(refs, n=4, mode="paper", reward=None, **kw):
    sim = {"env": {"observation": {"mode": mode}, **({"reward": reward} if reward else {})}}
    return make_vector_env(refs, sim, n, **kw)


def _run(env, policy, steps, seed=3):
    obs, _ = env.reset(seed=seed)
    infos = []
    for _ in range(steps):
        obs, r, te, tr, info = env.step(policy(obs))
        infos.append(info)
    return infos


def test_same_seed_gives_every_controller_the_same_tremor_and_twin(refs):
    env = _env(refs, n=3)
    rng = np.random.default_rng(0)
    zero = _run(env, lambda o: -np.ones((3, 7), np.float32), 90)
    rand = _run(env, lambda o: rng.uniform(-1, 1, (3, 7)).astype(np.float32), 90)  # spans 2+ episodes
    for a, b in zip(zero, rand):
        np.testing.assert_array_equal(a["tremor_torque"], b["tremor_torque"])
        np.testing.assert_array_equal(a["deviation_free"], b["deviation_free"])
        np.testing.assert_array_equal(a["reference_index"], b["reference_index"])
    assert any(not np.allclose(a["deviation"], b["deviation"]) for a, b in zip(zero, rand))
    other = _run(env, lambda o: -np.ones((3, 7), np.float32), 5, seed=4)
    assert not np.allclose(other[0]["tremor_torque"], zero[0]["tremor_torque"])


def test_state_is_carried_across_steps_by_the_exact_zoh_step(refs):
    env = _env(refs, n=2)
    obs, _ = env.reset(seed=1)
    x = np.zeros((2, 14))
    rng = np.random.default_rng(1)
    for _ in range(30):
        priv = env.privileged()
        a = rng.uniform(-1, 1, (2, 7)).astype(np.float32)
        tau = priv["tremor_torque"] + np.einsum("njk,nk->nj", priv["torque_matrix"], env.forces(a) * priv["precision"])
        x = env.dynamics.step(x, tau)
        obs, r, te, tr, info = env.step(a)
        np.testing.assert_allclose(info["tremor_torque"] + info["exo_torque"], tau, atol=1e-12)
        np.testing.assert_allclose(info["deviation"], x[:, :7], atol=1e-12)
    assert np.abs(x[:, EFE]).max() > 1e-3  # the tremor moved the arm


def test_zero_force_deviation_equals_the_twin_and_tremor_only_on_the_case_axes(refs):
    env = _env(refs, n=2, case="SAA-EFE")
    infos = _run(env, lambda o: -np.ones((2, 7), np.float32), 20)
    for info in infos:
        np.testing.assert_array_equal(info["deviation"], info["deviation_free"])
        np.testing.assert_array_equal(info["hand_pos"], info["hand_pos_free"])
        assert np.all(info["tremor_torque"][:, [0, 2, 4, 5, 6]] == 0.0)
        assert np.all(info["tremor_mask"] == np.array([0, 1, 0, 1, 0, 0, 0], bool))
        assert np.all(info["forces"] == 0.0)
        assert all(np.all(info["reward_terms"][t] == 0.0) for t in ("unwanted", "force", "smooth"))
    assert np.abs(np.array([i["tremor_torque"][:, 1] for i in infos])).max() > 0


def test_observation_never_holds_the_tremor_of_the_step_being_acted_on(refs):
    env = _env(refs, n=2)
    obs, _ = env.reset(seed=2)
    view = lambda o: env.obs_buffer.view(o, "tremor")  # noqa: E731
    assert np.all(view(obs) == 0.0)
    prev = None
    for _ in range(10):
        upcoming = env.privileged()["tremor_torque"]
        obs, r, te, tr, info = env.step(np.zeros((2, 7), np.float32))
        np.testing.assert_array_equal(info["tremor_torque"], upcoming)
        newest = view(obs)[:, 0] * env.max_tremor_torque
        np.testing.assert_allclose(newest, info["tremor_torque"], rtol=1e-6, atol=1e-6)
        if prev is not None:
            np.testing.assert_allclose(view(obs)[:, 1] * env.max_tremor_torque, prev, rtol=1e-6, atol=1e-6)
        prev = info["tremor_torque"]


def test_autoreset_same_step_truncates_at_the_end_of_the_recording(refs):
    env = _env(refs, n=2, assignment="cyclic")
    assert env.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    obs, _ = env.reset(seed=0)
    a = np.ones((2, 7), np.float32)
    for k in range(39):
        obs, r, te, tr, info = env.step(a)
        assert ("final_obs" in info) == (k == 38)
    assert tr.all() and not te.any() and np.all(info["step"] == 38)
    assert info["_final_obs"].all()
    forces = env.obs_buffer.view(info["final_obs"], "force")
    assert np.all(forces[:, 0] > 0) and np.all(env.obs_buffer.view(obs, "force") == 0)  # new episode
    assert np.all(env.episode_step == 0)
    obs, r, te, tr, info = env.step(a)
    assert np.all(info["step"] == 0) and np.all(info["episode_index"] == 1)


def test_autoreset_next_step_restarts_ended_envs_with_the_step_of_a_reset(refs):
    env = _env(refs, n=2, assignment="cyclic", autoreset_mode=AutoresetMode.NEXT_STEP)
    obs, reset_info = env.reset(seed=0)
    a = np.ones((2, 7), np.float32)
    for _ in range(39):
        last, r, te, tr, info = env.step(a)
    assert tr.all() and "final_obs" not in info and np.all(env.obs_buffer.view(last, "force")[:, 0] > 0)
    obs, r, te, tr, info = env.step(a)  # the action is ignored: the next episode's first observation
    assert np.all(r == 0.0) and not (te | tr).any() and np.all(info["step"] == -1)
    assert np.all(info["forces"] == 0.0) and np.all(info["deviation"] == 0.0) and np.all(env.episode_step == 0)
    assert all(np.all(t == 0.0) for t in info["reward_terms"].values())
    np.testing.assert_array_equal(info["hand_pos"], info["hand_pos_free"])
    np.testing.assert_array_equal(info["q_ref"], env.privileged()["q_ref"])
    assert np.all(env.obs_buffer.view(obs, "force") == 0.0) and np.all(info["episode_index"] == 1)
    assert info["reference_index"].tolist() == [2, 3] != reset_info["reference_index"].tolist()
    obs, r, te, tr, info = env.step(a)
    assert np.all(info["step"] == 0) and np.all(info["forces"] > 0)


def test_cyclic_and_fixed_assignment_of_recordings(refs):
    env = _env(refs, n=3, assignment="cyclic")
    env.reset(seed=0)
    seen = [env._reset_info()["reference_index"].tolist()]
    for _ in range(2):
        for _ in range(39):
            env.step(np.zeros((3, 7), np.float32))
        seen.append(env._reset_info()["reference_index"].tolist())
    assert seen == [[0, 1, 2], [3, 0, 1], [2, 3, 0]]
    fixed = _env(refs, n=5, assignment="fixed")
    _, info = fixed.reset(seed=0)
    assert info["reference_index"].tolist() == [0, 1, 2, 3, 0]
    assert info["group"].tolist() == [refs[i].group for i in [0, 1, 2, 3, 0]]


def test_train_and_test_ranges_differ_and_bad_arguments_are_rejected(refs):
    amp = {}
    for ranges in ("train", "test"):
        env = _env(refs, n=1, ranges=ranges)
        infos = _run(env, lambda o: np.zeros((1, 7), np.float32), 5, seed=9)
        amp[ranges] = infos[0]["tremor_torque"]
    assert not np.allclose(amp["train"], amp["test"])
    for bad in (dict(ranges="val"), dict(assignment="shuffle"), dict(case="ELBOW")):
        with pytest.raises(ValueError):
            _env(refs, **bad)


def test_action_maps_to_clipped_forces_scaled_by_precision(refs):
    env = _env(refs, n=2)
    env.reset(seed=0)
    a = np.array([[-1, 1, 0, 3, -3, 0.5, -0.5]] * 2, np.float32)
    np.testing.assert_allclose(env.forces(a), np.clip((a + 1) / 2, 0, 1) * env.f_max)
    p = env.privileged()["precision"]
    _, _, _, _, info = env.step(a)
    np.testing.assert_allclose(info["forces"], env.forces(a) * p)


def test_paper_preset_has_80_values_and_every_layout_names_each_column(refs):
    sim = {"env": {"observation": shipped("sim.env.observation", ["experiment=paper"])}}
    env = make_vector_env(refs, sim, 2)
    assert env.single_observation_space.shape == (80,) and len(env.observation_layout()) == 80
    for mode in ("paper", "sensor"):
        env = _env(refs, n=2, mode=mode)
        obs, _ = env.reset(seed=0)
        names = env.observation_layout()
        assert len(names) == obs.shape[1] == env.single_observation_space.shape[0]
        assert len(set(names)) == len(names) and obs.dtype == np.float32
    assert "angle[t].EFE" in names and "mask.EFE" in names
    assert not any(n.startswith(("tremor[", "joint", "cable")) for n in names)  # sensor: no privileged data
    assert "tremor_estimate[t-1].EFE" in names  # the device's own estimate, from its IMUs and load cells


def test_sensor_observation_is_the_noisy_measured_pose(refs):
    env = _env(refs, n=2, mode="sensor")
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, r, te, tr, info = env.step(np.zeros((2, 7), np.float32))
    angle = env.obs_buffer.view(obs, "angle")[:, 0] * (np.pi / 2)
    true = (info["q_ref"] + info["deviation"])[:, :5]
    err = np.rad2deg(angle - true)
    assert 0 < np.abs(err).max() < 5 * env.config.observation.angle_noise_deg
    assert np.all(env.obs_buffer.view(obs, "mask")[:, 0, EFE] == 1)


def test_divergence_terminates(refs):
    sim = {"env": {"max_deviation_deg": 1e-4}}
    env = make_vector_env(refs, sim, 2)
    env.reset(seed=0)
    terminated = False
    for _ in range(10):
        obs, r, te, tr, info = env.step(np.zeros((2, 7), np.float32))
        terminated |= te.any()
        assert not (te & tr).any()
    assert terminated


def test_factory_reads_the_sim_section_of_params_yaml(refs, repo_root):
    from pipeline.config import load_params

    sim = load_params(repo_root / "params.yaml")["sim"]
    parts = sim_parts(sim)
    assert isinstance(parts, SimParts) and isinstance(parts.env, EnvConfig)
    env = make_vector_env(refs, sim, num_envs=None, ranges="test", seed=0, case="EFE")
    assert env.num_envs == len(refs)
    for bad, word in [({"unknown_key": 1}, "unknown_key"), ({"assignment": "x"}, "assignment"),
                      ({"observation": {"mode": "x"}}, "mode"), ({"tremor_axes": "FOO"}, "FOO")]:
        with pytest.raises(ConfigError, match=word):
            sim_parts(sim_changed({"env": bad}))


@pytest.mark.parametrize("mode", ["paper", "sensor"])
def test_pickled_env_resumes_identically(refs, mode):
    import pickle

    env = _env(refs, n=2, mode=mode)
    env.reset(seed=4)
    a = np.full((2, 7), -0.5, np.float32)
    for _ in range(50):  # into the second episode
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(40):
        out_a, out_b = env.step(a), clone.step(a)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        np.testing.assert_array_equal(out_a[1], out_b[1])
        np.testing.assert_array_equal(out_a[4]["deviation_free"], out_b[4]["deviation_free"])


@pytest.mark.parametrize("mode", ["paper", "sensor"])
def test_returned_data_is_new_every_step_and_never_modified_later(refs, mode):
    import copy

    from gymnasium.utils.passive_env_checker import data_shares_objects

    env = _env(refs, n=3, mode=mode)
    held = [(env.reset(seed=2),) * 2]
    rng = np.random.default_rng(0)
    for _ in range(45):  # across the autoreset at step 39
        out = env.step(rng.uniform(-1, 1, (3, 7)).astype(np.float32))
        assert not data_shares_objects(held[-1][0], out)
        held.append((out, copy.deepcopy(out)))
    for live, frozen in held[1:]:
        for a, b in zip(live[:4], frozen[:4]):
            np.testing.assert_array_equal(a, b)
        for key, value in frozen[4].items():
            if isinstance(value, dict):
                for term, v in value.items():
                    np.testing.assert_array_equal(live[4][key][term], v)
            else:
                np.testing.assert_array_equal(live[4][key], value, err_msg=key)


def test_slow_torque_block_is_the_low_passed_past_exo_torque(refs):
    from tests.shipped import shipped_config, K_NOMINAL

    for mode in ("paper", "sensor"):
        env = _env(refs, n=2, mode=mode, reward={"form": "paper"})  # the paper form's drift term reads the block
        names = env.observation_layout()
        assert [n for n in names if n.startswith("slow_torque")] == [f"slow_torque[t-1].{j}" for j in
                                                                       ("SFE", "SAA", "SEIR", "EFE", "FPS", "WFE", "WRUD")]
        obs, _ = env.reset(seed=0)
        view = lambda o: env.obs_buffer.view(o, "slow_torque")[:, 0]  # noqa: E731
        assert np.all(view(obs) == 0.0)  # nothing applied before the first step
        alpha = np.exp(-2 * np.pi * env.config.slow_torque_hz * env.dt)
        s = np.zeros((2, 7))
        rng = np.random.default_rng(0)
        for k in range(30):
            obs, _, _, _, info = env.step(rng.uniform(-1, 1, (2, 7)).astype(np.float32))
            s = alpha * s + (1 - alpha) * info["exo_torque"]  # includes only the steps already taken
            expected = np.rad2deg(s @ np.linalg.inv(K_NOMINAL).T)
            np.testing.assert_allclose(view(obs), expected, rtol=1e-4, atol=1e-5)
            np.testing.assert_allclose(info["reward_terms"]["drift"],
                                       np.exp(-np.sum((expected / env.config.reward.paper.drift_scale_deg) ** 2, axis=1)) - 1,
                                       rtol=1e-4)
    for _ in range(9):  # to the end of the 39-step episodes: autoreset starts the next one relaxed
        obs, _, _, truncated, info = env.step(np.ones((2, 7), np.float32))
    assert truncated.all() and np.all(view(obs) == 0.0) and np.any(view(info["final_obs"]) != 0.0, axis=1).all()
    assert "slow_torque" not in make_vector_env(refs, {"env": {"observation": shipped("sim.env.observation", ["experiment=paper"])}}, 1).obs_buffer.blocks


def test_joint_torque_actions_are_allocated_to_the_cables_on_the_tremor_axes(refs):
    for mode in ("paper", "sensor"):
        env = make_vector_env(refs, {"env": {"action": "torque", "observation": {"mode": mode}}}, 4, case="EFE")
        assert env.single_action_space.shape == (7,)
        env.reset(seed=0)
        assert np.all(env.forces(np.zeros((4, 7), np.float32)) < 1e-6)  # no torque wanted: no force
        flex, ext = np.zeros((4, 7), np.float32), np.zeros((4, 7), np.float32)
        flex[:, EFE], ext[:, EFE] = 0.25, -0.25
        m = env.exo.torque_matrix(env.privileged()["q_ref"])  # nominal geometry at the (reference) pose
        tau = np.einsum("njk,nk->nj", m, env.forces(flex))
        np.testing.assert_allclose(tau[:, EFE], 1.25, rtol=0.02)  # 0.25 · 5 N·m of flexion
        assert np.abs(np.delete(tau, EFE, axis=1)).max() < 0.5
        tau = np.einsum("njk,nk->nj", m, env.forces(ext))  # extension: as much as the pose's cables allow
        assert np.all(tau[:, EFE] <= 1e-9) and np.all(tau[:, EFE] >= -1.25 * 1.02) and tau[:, EFE].min() < -0.5
        other = flex.copy()
        other[:, 0] = 1.0  # SFE is not a tremor axis of this case: ignored
        np.testing.assert_allclose(env.forces(other), env.forces(flex))
        _, _, _, _, info = env.step(flex)
        assert info["exo_torque"][:, EFE].min() > 1.0
    with pytest.raises(ValueError, match="env.action must be one of"):
        shipped_config(EnvConfig, action="velocity")


def test_paper_form_deviation_drift_penalises_the_low_passed_deviation_and_observes_the_slow_torque(refs):
    a = np.random.default_rng(0).uniform(-1, 1, (12, 2, 7)).astype(np.float32)
    runs = {}
    for drift in ("torque", "deviation"):
        for mode in ("paper", "sensor"):
            env = make_vector_env(refs, {"env": {"reward": {"form": "paper", "drift": drift}, "observation": {"mode": mode}}},
                                  2, case="EFE")
            obs, _ = env.reset(seed=4)
            v, rows = np.zeros((2, 7)), []
            d0 = np.deg2rad(env.config.reward.paper.drift_scale_deg)
            for step in a:
                obs, _, _, _, info = env.step(step)
                v = env.slow_alpha * v + (1.0 - env.slow_alpha) * info["deviation"]
                rows.append((info["reward_terms"]["drift"], np.exp(-((v / d0) ** 2).sum(axis=1)) - 1.0,
                             env.obs_buffer.view(obs, "slow_torque")[:, 0] * np.pi / 180.0, v))
            runs[drift, mode] = rows
    for mode in ("paper", "sensor"):
        for term, expected, _, _ in runs["deviation", mode]:
            np.testing.assert_allclose(term, expected, rtol=1e-9, atol=1e-12)
        assert not np.allclose([r[0] for r in runs["torque", mode]], [r[0] for r in runs["deviation", mode]])
    for mode in ("paper", "sensor"):  # the device cannot know v: the block stays K⁻¹·s
        for (_, _, dev_obs, v), (_, _, torque_obs, _) in zip(runs["deviation", mode], runs["torque", mode]):
            np.testing.assert_array_equal(dev_obs, torque_obs)
            assert np.abs(v).max() > 0
    with pytest.raises(ValueError, match="reward.drift must be one of"):
        shipped_config(RewardConfig, drift="position")


@pytest.mark.parametrize("base, mode", [("classical", "sensor"), ("predictive", "paper")])
def test_residual_adds_the_policy_action_to_the_baseline_inside_the_environment(refs, base, mode):
    from pipeline.sim.baselines import make_controller

    cfg = {"env": {"observation": {"mode": mode}}}
    plain = make_vector_env(refs, cfg, 3, case="EFE")
    ctrl = make_controller(base, plain)
    residual = make_vector_env(refs, {"env": {**cfg["env"], "residual": base, "residual_scale": 0.5}}, 3, case="EFE")
    nudge = np.zeros((3, 7), np.float32)
    nudge[:, 2] = 0.4
    obs_p, _ = plain.reset(seed=5)
    obs_r, _ = residual.reset(seed=5)
    for step in range(60):  # spans an autoreset (39-step episodes): the baseline restarts with the episode
        a = ctrl.act(obs_p, plain)
        a[:, 2] = np.clip(a[:, 2] + 0.5 * 0.4, -1, 1)
        obs_p, r_p, _, _, info_p = plain.step(a)
        obs_r, r_r, _, _, info_r = residual.step(nudge)  # the baseline's command plus ρ·a
        np.testing.assert_allclose(info_r["forces"], info_p["forces"], rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(r_r, r_p, rtol=1e-5, atol=1e-6)
    assert np.abs(info_r["forces"]).max() > 0.0


def test_residual_tremor_ref_scales_the_residual_with_the_cases_peak_tremor_torque(refs):
    env_cfg = {"residual": "predictive", "residual_scale": 0.2, "residual_tremor_ref": 10.0}
    peaks = {}
    for case in ("SFE", "SEIR", "SAA-SEIR"):
        env = make_vector_env(refs, {"env": env_cfg}, 2, case=case)
        peaks[case] = float((env.tremor.max_torque * env.tremor.axis_scale)[env.tremor_mask].max())
        assert env.residual_authority == pytest.approx(0.2 * peaks[case] / 10.0)
    assert peaks["SEIR"] < peaks["SAA-SEIR"] < peaks["SFE"]  # the largest of the case's axes
    fixed = make_vector_env(refs, {"env": {**env_cfg, "residual_tremor_ref": 0.0}}, 2, case="SEIR")
    assert fixed.residual_authority == 0.2  # 0: ρ is a fraction of each cable's range, whatever the case
    nudge = np.zeros((2, 7), np.float32)
    nudge[:, 2] = 1.0
    scaled = make_vector_env(refs, {"env": env_cfg}, 2, case="SEIR")
    for e in (fixed, scaled):
        e.reset(seed=3)
    gap = fixed.residual_actions(nudge) - scaled.residual_actions(nudge)  # the same baseline, two authorities
    np.testing.assert_allclose(gap[:, 2], 0.2 - scaled.residual_authority, rtol=1e-5)
    np.testing.assert_allclose(np.delete(gap, 2, axis=1), 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="residual_tremor_ref must be >= 0"):
        shipped_config(EnvConfig, residual="predictive", residual_tremor_ref=-1.0)


def test_residual_needs_its_baselines_observation_and_force_actions():
    with pytest.raises(ValueError, match="observation.mode=sensor"):
        shipped_config(EnvConfig, residual="classical")
    with pytest.raises(ValueError, match="observation.mode=paper"):
        shipped_config(EnvConfig, residual="predictive", observation=shipped_config(ObservationConfig, mode="sensor"))
    with pytest.raises(ValueError, match="env.action=force"):
        shipped_config(EnvConfig, residual="predictive", action="torque")
    with pytest.raises(ValueError, match="env.residual must be one of"):
        shipped_config(EnvConfig, residual="pid")
    with pytest.raises(ValueError, match="residual_scale"):
        shipped_config(EnvConfig, residual="predictive", residual_scale=0.0)
    assert shipped_config(EnvConfig, residual="baseline").residual_base == "predictive"
    assert shipped_config(EnvConfig, residual="baseline", observation=shipped_config(ObservationConfig, mode="sensor")).residual_base == "classical"
    assert shipped_config(EnvConfig).residual_base == "none"


@pytest.mark.parametrize("balance", [-0.5, 1.5])
def test_axis_balance_outside_zero_to_one_is_refused(balance):
    with pytest.raises(ValueError, match="axis_balance must be in"):
        shipped_config(EnvConfig, axis_balance=balance)


def test_env_gives_its_allocations_the_tremor_axes_weights(refs):
    env = make_vector_env(refs, {"env": {"axis_balance": 1.0}}, 2, case="SFE-SEIR")
    np.testing.assert_allclose(env.axis_weights[[0, 2]], [1.0, 16.0])  # τ_max SFE 10, SEIR 2.5 N·m
    assert make_vector_env(refs, {"env": {"axis_balance": 0.0}}, 2, case="SFE-SEIR").axis_weights is None
