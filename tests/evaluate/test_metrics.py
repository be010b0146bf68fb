"""The evaluation's episode metrics on synthetic signals whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.evaluate import metrics as M

FS = 40.0
T = np.arange(300) / FS  # 7.5 s, an episode's length


def _sine(f_hz: float, amp: float = 1.0, phase: float = 0.0) -> np.ndarray:
    return amp * np.sin(2 * np.pi * f_hz * T + phase)


def test_hand_tremor_rms_reduction_is_an_amplitude_ratio():
    path = np.stack([0.3 * np.sin(2 * np.pi * 0.25 * T), np.zeros_like(T), np.zeros_like(T)], axis=1)
    tremor = np.stack([np.zeros_like(T), 0.01 * _sine(5.0), 0.01 * _sine(5.0, 1.0, 1.0)], axis=1)
    got = M.hand_tremor_reduction(path + 0.5 * tremor, path + tremor, FS)
    assert got == pytest.approx(50.0, abs=1.0)


def test_off_axis_torque_counts_only_joints_without_tremor():
    tau = np.zeros((4, 7))
    tau[:, 3] = 5.0  # tremor axis, not counted
    tau[:, 0] = [1.0, -1.0, 2.0, -2.0]
    tau[:, 1] = 0.5
    mask = np.zeros(7, bool)
    mask[3] = True
    got = M.off_axis_torque(tau, mask)
    assert got["mean"] == pytest.approx(2.0)
    assert got["peak"] == pytest.approx(2.0)
    assert got["rms"] == pytest.approx(np.sqrt((1 + 1 + 4 + 4 + 4 * 0.25) / (4 * 6)))


def test_effort_mean_peak_and_jerk_of_a_ramp_and_an_alternation():
    forces = np.stack([np.arange(10.0), np.tile([0.0, 4.0], 5)], axis=1)
    got = M.effort(forces)
    np.testing.assert_allclose(got["mean"], [4.5, 2.0])
    np.testing.assert_allclose(got["peak"], [9.0, 4.0])
    np.testing.assert_allclose(got["jerk"], [0.0, 8.0])  # a ramp is smooth; 0,4,0 → |d2| = 8


def test_paper_torque_reduced_counts_steps_with_any_axis_reduced():
    tremor = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [1.0, 1.0]])
    exo = np.array([[-0.5, 0.0], [0.5, 0.5], [0.5, 0.5], [0.0, -3.0]])
    mask = np.array([True, True])
    # step 0: axis 0 reduced; 1: both worse; 2: axis 1 reduced; 3: axis 1 worse, axis 0 equal
    assert M.paper_torque_reduced_pct(tremor, exo, mask) == pytest.approx(50.0)


def test_paper_reduction_drops_worsening_steps_as_the_paper_does():
    free = np.array([1.0, 1.0, 1.0, 1.0])
    ctrl = np.array([0.5, 0.0, 3.0, 1.0])  # 50 %, 100 %, −200 % (dropped), 0 % (not reduced)
    share, mean = M.paper_reduction(ctrl, free)
    assert share == pytest.approx(50.0) and mean == pytest.approx(75.0)


def test_paper_metrics_bundle_per_tremor_joint():
    n = 50
    rng = np.random.default_rng(0)
    dev_free = rng.normal(size=(n, 7))
    hand_ref = np.zeros((n, 3))
    hand_free = rng.normal(size=(n, 3))
    mask = np.zeros(7, bool)
    mask[[1, 3]] = True
    got = M.paper_metrics(np.ones((n, 7)), -0.5 * np.ones((n, 7)), 0.4 * dev_free, dev_free,
                          0.4 * hand_free, hand_free, hand_ref, mask)
    assert got["torque_reduced_pct"] == 100.0
    assert got["hand_reduced_pct"] == 100.0
    assert got["hand_mean_reduction_pct"] == pytest.approx(60.0)
    np.testing.assert_allclose(got["joint_angle_reduction_pct"], [60.0, 60.0])


def test_distribution_reports_quartiles_and_the_worst_five_percent():
    values = np.arange(101.0)  # 0 … 100
    d = M.distribution(values)
    assert (d["median"], d["q1"], d["q3"], d["worst5"], d["n"]) == (50.0, 25.0, 75.0, 5.0, 101)
    assert M.distribution(values, higher_is_better=False)["worst5"] == 95.0
    assert M.distribution([np.nan, 1.0])["n"] == 1
    assert M.distribution([])["n"] == 0


