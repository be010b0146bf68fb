"""Baselines: zero force, the privileged oracle (bounded least squares) and the sensor-only classical."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear
from scipy.signal import welch

from pipeline.sim.allocation import allocate_forces, tremor_axis_weights
from pipeline.sim.baselines import make_controller
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env

EFE = 3


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), movements=["elbow_flexion", "shoulder_flexion"], takes=1, n_steps=(200,))
    return load_references([path])


@pytest.mark.parametrize("axis_weights", [None, np.array([1.0, 1, 1, 9.0, 1, 1, 1])])
def test_allocation_matches_scipy_bounded_least_squares(axis_weights):
    rng = np.random.default_rng(0)
    n, lam, mu = 16, 0.3, 1e-4
    f_max = np.array([20.0, 20.0, 40, 40, 40, 40, 40])
    m = rng.normal(0, 0.05, (n, 7, 7))
    tau = rng.normal(0, 2.0, (n, 7))
    mask = np.array([1, 0, 0, 1, 0, 0, 0], bool)
    forces = allocate_forces(m, tau, mask, f_max, lam, mu, iterations=400, axis_weights=axis_weights)
    w = np.where(mask, 1.0 if axis_weights is None else axis_weights, lam)
    for i in range(n):
        a = np.vstack([np.sqrt(w)[:, None] * m[i] * f_max, np.sqrt(mu) * np.eye(7)])
        b = np.concatenate([np.sqrt(w) * tau[i] * mask, np.zeros(7)])
        best = lsq_linear(a, b, bounds=(0, 1)).x
        cost = lambda u: np.sum((a @ u - b) ** 2)  # noqa: E731
        assert cost(forces[i] / f_max) <= cost(best) + 1e-3 * cost(np.zeros(7)) + 1e-9
        assert np.all(forces[i] >= 0) and np.all(forces[i] <= f_max + 1e-12)


def test_tremor_axis_weights_count_each_axis_against_its_own_tremor():
    max_torque = np.array([10.0, 5.0, 2.5, 5.0, 5.0, 0.5, 0.5])
    sfe_seir = np.array([1, 0, 1, 0, 0, 0, 0], bool)
    assert tremor_axis_weights(max_torque, sfe_seir, 0.0) is None  # in N·m: every weight 1
    np.testing.assert_allclose(tremor_axis_weights(max_torque, sfe_seir, 1.0)[[0, 2]], [1.0, 16.0])
    np.testing.assert_allclose(tremor_axis_weights(max_torque, sfe_seir, 0.5)[[0, 2]], [1.0, 4.0])
    for axis in range(4):  # one tremor axis: its weight is 1 whatever the balance
        single = np.eye(7, dtype=bool)[axis]
        assert tremor_axis_weights(max_torque, single, 1.0)[axis] == 1.0


def _band_power(x):
    f, p = welch(x, fs=40.0, axis=0, nperseg=64)
    return p[(f >= 3) & (f <= 13)].sum(axis=0)


def _run(refs, name, mode, steps=199, case="EFE", axis_balance=1.0, axis=EFE):
    env = make_vector_env(refs, {"env": {"observation": {"mode": mode}, "axis_balance": axis_balance}}, 2, ranges="test",
                          seed=7, case=case, assignment="fixed")
    ctrl = make_controller(name, env)
    if name != "oracle":
        env.privileged = None  # only the oracle may look: any other call fails
    obs, _ = env.reset(seed=7)
    dev, free, tremor = [], [], []
    for _ in range(steps):
        a = ctrl.act(obs, env)
        assert a.shape == (2, 7) and np.all(np.abs(a) <= 1.0)
        obs, r, te, tr, info = env.step(a)
        dev.append(info["deviation"][:, axis])
        free.append(info["deviation_free"][:, axis])
        tremor.append(info["tremor_torque"])
    return 1.0 - _band_power(np.array(dev)[40:]) / _band_power(np.array(free)[40:]), np.array(tremor)


def test_none_leaves_the_tremor_and_baselines_share_its_realisation(refs):
    red_none, tremor_none = _run(refs, "none", "paper", steps=120)
    np.testing.assert_allclose(red_none, 0.0, atol=1e-12)
    _, tremor_oracle = _run(refs, "oracle", "paper", steps=120)
    _, tremor_classical = _run(refs, "classical", "sensor", steps=120)
    np.testing.assert_array_equal(tremor_none, tremor_oracle)
    np.testing.assert_array_equal(tremor_none, tremor_classical)


def test_oracle_and_classical_suppress_elbow_tremor(refs):
    red_oracle, _ = _run(refs, "oracle", "paper")
    red_classical, _ = _run(refs, "classical", "sensor")
    assert np.all(red_oracle > 0.5), red_oracle
    assert np.all(red_classical > 0.2), red_classical


def test_predictive_suppresses_elbow_tremor_from_the_paper_observation_alone(refs):
    red_predictive, _ = _run(refs, "predictive", "paper")  # env.privileged is disabled in _run
    assert np.all(red_predictive > 0.5), red_predictive  # the oracle's threshold, without its privileges


def test_axis_balance_keeps_the_smaller_tremor_axis_from_being_amplified(refs):
    """SFE's tremor torque is 4 times SEIR's: weighed in N·m (balance 0) the allocation cancels SFE at
    SEIR's expense and amplifies it; weighed against each axis' own tremor (balance 1) it suppresses it."""
    seir = 2
    red = {b: _run(refs, "predictive", "paper", case="SFE-SEIR", axis_balance=b, axis=seir)[0] for b in (0.0, 1.0)}
    assert red[0.0].min() < 0, red  # amplified on at least one episode
    assert np.all(red[1.0] > 0.3), red


def test_predictive_needs_the_paper_observation(refs):
    env = make_vector_env(refs, {"env": {"observation": {"mode": "sensor"}}}, 2)
    with pytest.raises(ValueError, match="paper"):
        make_controller("predictive", env)


def test_classical_needs_the_sensor_observation_and_names_are_checked(refs):
    env = make_vector_env(refs, {}, 2)
    with pytest.raises(ValueError, match="sensor"):
        make_controller("classical", env)
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("pid", env)


@pytest.mark.parametrize("name", ["oracle", "predictive"])
def test_drift_weight_trades_suppression_for_less_slow_torque(refs, name):
    def run(beta):
        env = make_vector_env(refs, {}, 2, ranges="test", seed=7, case="EFE", assignment="fixed")
        ctrl = make_controller(name, env, drift_weight=beta)
        obs, _ = env.reset(seed=7)
        d = []
        for _ in range(150):
            obs, r, te, tr, info = env.step(ctrl.act(obs, env))
            d.append(np.abs(env.obs_buffer.view(obs, "slow_torque")[:, 0]).max(axis=1))
        return np.mean(d[40:])

    assert run(1.0) < 0.8 * run(0.0)
