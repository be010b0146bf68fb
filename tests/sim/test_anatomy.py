"""Arm dynamics: the checks of docs/model.md §1, and exactness of the ZOH step against solve_ivp."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pipeline.arm import JOINTS
from pipeline.body import AnatomyConfig
from tests.shipped import D_NOMINAL, I_NOMINAL, K_NOMINAL, NOMINAL, shipped_config
from pipeline.sim.anatomy import (
    JointDynamics,
    continuous_system,
    frequency_response,
    modal_frequencies_hz,
    sample_anatomy,
)

EFE, WRUD = JOINTS.index("EFE"), JOINTS.index("WRUD")


def test_nominal_matrices_are_symmetric_positive_definite_with_the_published_smallest_eigenvalues():
    smallest = []
    for m in (I_NOMINAL, D_NOMINAL, K_NOMINAL):
        assert np.array_equal(m, m.T)
        smallest.append(np.linalg.eigvalsh(m).min())
    np.testing.assert_allclose(smallest, [0.00106, 0.0197, 0.714], rtol=5e-3)


def test_modal_frequencies_match_the_documented_model():
    f = modal_frequencies_hz(I_NOMINAL, D_NOMINAL, K_NOMINAL)
    np.testing.assert_allclose(f, [0.67, 1.08, 1.63, 1.90, 3.05, 4.56, 8.50], atol=0.01)


def test_5hz_efe_torque_steady_state_amplitudes_from_frequency_response():
    amp_deg = np.degrees(np.abs(frequency_response(I_NOMINAL, D_NOMINAL, K_NOMINAL, 5.0)[:, EFE]) * 5.0)
    assert amp_deg[EFE] == pytest.approx(4.5, abs=0.05)
    assert amp_deg[WRUD] == pytest.approx(12.5, abs=0.05)


def test_5hz_efe_torque_steady_state_amplitudes_when_stepping():
    """The discrete system driven by a 5 N·m, 5 Hz EFE sinusoid (sampled finely) settles to §1's amplitudes."""
    dt = 0.001
    dyn = JointDynamics(dt, I_NOMINAL, D_NOMINAL, K_NOMINAL, n=1)
    t = np.arange(int(12.0 / dt)) * dt
    tau = np.zeros((len(t), 7))
    tau[:, EFE] = 5.0 * np.sin(2 * np.pi * 5.0 * (t + dt / 2))  # ZOH sample at the step's midpoint
    x = np.zeros((1, 14))
    qs = []
    for k in range(len(t)):
        x = dyn.step(x, tau[k : k + 1])
        qs.append(x[0, :7])
    tail = np.degrees(np.array(qs)[-int(2.0 / dt) :])  # last 2 s, after > 8 s of settling
    half_p2p = (tail.max(axis=0) - tail.min(axis=0)) / 2
    assert half_p2p[EFE] == pytest.approx(4.5, abs=0.1)
    assert half_p2p[WRUD] == pytest.approx(12.5, abs=0.2)


def test_zoh_step_agrees_with_solve_ivp_over_10s():
    dt = 0.025
    rng = np.random.default_rng(3)
    n_steps = int(10.0 / dt)
    tau = rng.normal(0.0, 2.0, size=(n_steps, 7))  # piecewise constant over each step
    dyn = JointDynamics(dt, I_NOMINAL, D_NOMINAL, K_NOMINAL, n=1)
    x = np.zeros((1, 14))
    xs = []
    for k in range(n_steps):
        x = dyn.step(x, tau[k : k + 1])
        xs.append(x[0])
    a, b = continuous_system(I_NOMINAL, D_NOMINAL, K_NOMINAL)
    y, ref = np.zeros(14), []
    for k in range(n_steps):  # one solve per step: the torque is constant within it
        drive = b @ tau[k]
        sol = solve_ivp(lambda t, y: a @ y + drive, (0.0, dt), y, method="DOP853", rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
        ref.append(y)
    ref = np.array(ref)
    err = np.abs(np.array(xs) - ref).max(axis=0)
    scale = np.abs(ref).max(axis=0)
    assert np.all(err <= 1e-5 * scale + 1e-9), err / scale


def test_state_is_carried_from_step_to_step():
    """A torque impulse keeps the arm moving afterwards (no restart from rest, docs/model.md §8.1)."""
    dyn = JointDynamics(0.025, I_NOMINAL, D_NOMINAL, K_NOMINAL, n=1)
    x = dyn.step(np.zeros((1, 14)), np.eye(7)[[EFE]] * 5.0)
    x2 = dyn.step(x, np.zeros((1, 7)))
    assert abs(x2[0, EFE]) > abs(x[0, EFE]) > 0


def test_batched_step_equals_per_environment_step_and_set_rediscretises_only_given_envs():
    rng = np.random.default_rng(0)
    I, D, K = sample_anatomy(rng, (0.9, 1.1), 5, NOMINAL)
    dyn = JointDynamics(0.025, I, D, K)
    x = rng.normal(size=(5, 14))
    tau = rng.normal(size=(5, 7))
    batched = dyn.step(x, tau)
    for i in range(5):
        single = JointDynamics(0.025, I[i], D[i], K[i], n=1).step(x[i : i + 1], tau[i : i + 1])
        np.testing.assert_allclose(batched[i], single[0], rtol=1e-12, atol=1e-14)
    before = dyn.phi.copy()
    dyn.set([2], I_NOMINAL, D_NOMINAL, K_NOMINAL)
    np.testing.assert_array_equal(dyn.phi[[0, 1, 3, 4]], before[[0, 1, 3, 4]])
    np.testing.assert_allclose(dyn.phi[2], JointDynamics(0.025, I_NOMINAL, D_NOMINAL, K_NOMINAL).phi[0])


def test_element_noise_is_symmetric_within_range_and_keeps_matrices_positive_definite():
    rng = np.random.default_rng(1)
    mats = sample_anatomy(rng, (0.9, 1.1), 2000, NOMINAL)
    for m, nominal in zip(mats, (I_NOMINAL, D_NOMINAL, K_NOMINAL)):
        np.testing.assert_array_equal(m, np.swapaxes(m, 1, 2))
        nz = nominal != 0
        ratio = m[:, nz] / nominal[nz]
        assert ratio.min() >= 0.9 and ratio.max() <= 1.1 and ratio.std() > 0.05
        assert np.all(m[:, ~nz] == 0)
        assert np.linalg.eigvalsh(m).min() > 0


def test_anatomy_config_defaults_are_the_nominal_matrices_and_bad_shapes_are_rejected():
    for got, want in zip(shipped_config(AnatomyConfig).matrices(), (I_NOMINAL, D_NOMINAL, K_NOMINAL)):
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match="inertia"):
        shipped_config(AnatomyConfig, inertia=[[1.0, 2.0], [3.0, 4.0]]).matrices()
