"""Reward: the paper's five terms, repaired so that nothing pays for nothing and jerk is penalised."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.reward_paper import TERMS, PaperReward as Reward, PaperRewardConfig as RewardConfig
from tests.shipped import shipped_config, MAX_TREMOR_TORQUE

F_MAX = np.array([20.0, 20.0, 40.0, 40.0, 40.0, 40.0, 40.0])
EFE = np.array([False, False, False, True, False, False, False])


def _reward(cfg=None):
    return Reward(cfg or shipped_config(RewardConfig), F_MAX, MAX_TREMOR_TORQUE, 20.0, 40.0)


def _call(tau_t, tau_x, f=None, f1=None, f2=None, mask=EFE):
    n = tau_t.shape[0]
    z = np.zeros((n, 7))
    return _reward()(tau_t, tau_x, np.broadcast_to(mask, (n, 7)), z if f is None else f, z if f1 is None else f1, z if f2 is None else f2)


def _tremor(value=3.0, n=1):
    t = np.zeros((n, 7))
    t[:, 3] = value
    return t


def test_zero_force_earns_exactly_zero_in_every_term_even_without_tremor():
    for tau in (_tremor(3.0), _tremor(-1.0), _tremor(0.0)):
        r, terms = _call(tau, np.zeros((1, 7)))
        assert set(terms) == set(TERMS)
        assert r[0] == 0.0 and all(v[0] == 0.0 for v in terms.values())


def test_cancelling_the_tremor_pays_and_making_it_worse_costs():
    tau = _tremor(3.0)
    cancel = -tau
    r_c, t_c = _call(tau, cancel)
    assert t_c["axis"][0] == 1.0 and t_c["torque"][0] > 0.85
    worse = tau.copy()
    r_w, t_w = _call(tau, worse)
    assert t_w["axis"][0] == 0.0 and t_w["torque"][0] < 0.0
    assert r_c[0] > 0.0 > r_w[0]


def test_no_division_by_zero_when_the_tremor_crosses_zero():
    r, terms = _call(_tremor(0.0), _tremor(0.5))  # torque added where there is no tremor
    assert np.isfinite(r).all() and terms["torque"][0] < 0.0 and terms["axis"][0] == 0.0


def test_smoothness_penalises_the_second_difference_of_force():
    tau = _tremor(1.0, n=3)
    f = np.full((3, 7), 10.0)
    constant = (f, f, f)
    ramp = (f, f - 2.0, f - 4.0)  # linear: zero second difference
    zigzag = (f, f + 8.0, f)
    _, t0 = _call(tau, np.zeros((3, 7)), *constant)
    _, t1 = _call(tau, np.zeros((3, 7)), *ramp)
    _, t2 = _call(tau, np.zeros((3, 7)), *zigzag)
    assert t0["smooth"][0] == 0.0 and t1["smooth"][0] == pytest.approx(0.0)
    assert -1.0 <= t2["smooth"][0] < 0.0


def test_force_costs_and_unwanted_torque_counts_only_off_the_tremor_axes():
    tau = _tremor(2.0)
    on_axis = np.zeros((1, 7))
    on_axis[0, 3] = -1.0
    off_axis = on_axis.copy()
    off_axis[0, 0] = 2.0
    _, t_on = _call(tau, on_axis, f=np.full((1, 7), 5.0))
    _, t_off = _call(tau, off_axis)
    assert t_on["unwanted"][0] == 0.0 and -1.0 < t_on["force"][0] < 0.0
    assert -1.0 < t_off["unwanted"][0] < 0.0


def test_paper_preset_has_the_papers_weights():
    cfg = shipped_config(RewardConfig, ["experiment=paper"])
    assert (cfg.w_axis, cfg.w_torque, cfg.w_force, cfg.w_smooth, cfg.w_unwanted) == (0.5, 0.9, 0.05, 0.05, 0.5)


def test_reward_is_the_weighted_sum_of_the_terms_with_the_papers_weights():
    cfg = shipped_config(RewardConfig, ["experiment=paper"])
    rng = np.random.default_rng(0)
    n = 16
    mask = rng.random((n, 7)) < 0.4
    args = [rng.normal(size=(n, 7)), rng.normal(size=(n, 7))] + [rng.uniform(0, 20, (n, 7)) for _ in range(3)]
    r, t = _reward(cfg)(args[0], args[1], mask, *args[2:])
    expected = sum(getattr(cfg, f"w_{k}") * t[k] for k in TERMS)
    np.testing.assert_allclose(r, expected)
    assert all(np.isfinite(v).all() for v in t.values())


def test_invalid_normalisers_are_rejected():
    with pytest.raises(ValueError):
        shipped_config(RewardConfig, torque_eps=0.0)


def _slow(torque_steps, alpha):
    """First-order low-pass s ← α·s + (1 − α)·τ of a torque sequence [T, 7], as the environment's."""
    s, out = np.zeros(7), []
    for tau in torque_steps:
        s = alpha * s + (1.0 - alpha) * tau
        out.append(s.copy())
    return np.array(out)


def _drift_terms(tau_x_seq, alpha=np.exp(-2 * np.pi * 1.0 * 0.025)):
    """r_drift per step for an exoskeleton torque sequence, d = K⁻¹·s with the nominal stiffness."""
    k_inv = np.linalg.inv(_stiffness())
    d = _slow(tau_x_seq, alpha) @ k_inv.T
    n = len(d)
    z = np.zeros((n, 7))
    _, t = _reward()(_tremor(1.0, n), tau_x_seq, np.broadcast_to(EFE, (n, 7)), z, z, z, d)
    return t["drift"]


def test_drift_is_zero_without_force_or_without_slow_torque():
    z = np.zeros((4, 7))
    _, t = _call(_tremor(2.0, 4), z)  # no drift argument
    assert np.all(t["drift"] == 0.0)
    assert np.all(_drift_terms(np.zeros((50, 7))) == 0.0)


def test_drift_is_bounded_and_penalises_a_constant_bias_more_than_a_zero_mean_torque():
    steps = np.arange(200)
    bias = np.zeros((200, 7))
    bias[:, 3] = 0.5  # 0.5 N·m constant elbow torque
    wave = np.zeros((200, 7))
    wave[:, 3] = 0.5 * np.sin(2 * np.pi * 5.0 * steps * 0.025)  # same peak, 5 Hz, zero mean
    huge = bias * 100.0
    t_bias, t_wave, t_huge = (_drift_terms(x) for x in (bias, wave, huge))
    assert np.all((t_bias > -1.0) & (t_bias <= 0.0)) and np.all((t_huge >= -1.0) & (t_huge <= 0.0))
    assert t_bias[100:].mean() < 5 * t_wave[100:].mean() < 0.0  # the bias costs far more
    assert t_bias[-1] == pytest.approx(np.exp(-np.sum((np.linalg.solve(_stiffness(), bias[0]) / np.deg2rad(2.0)) ** 2)) - 1.0, rel=1e-3)


def _stiffness():
    from tests.shipped import K_NOMINAL

    return K_NOMINAL


def test_drift_weight_enters_the_reward_and_the_paper_preset_drops_it():
    rng = np.random.default_rng(1)
    n = 8
    args = [rng.normal(size=(n, 7)), rng.normal(size=(n, 7))] + [rng.uniform(0, 20, (n, 7)) for _ in range(3)]
    d = rng.normal(scale=0.02, size=(n, 7))
    cfg = shipped_config(RewardConfig, w_drift=2.0)
    r, t = _reward(cfg)(args[0], args[1], EFE, *args[2:], d)
    np.testing.assert_allclose(r, sum(getattr(cfg, f"w_{k}") * t[k] for k in TERMS))
    assert np.all(t["drift"] < 0.0)
    assert shipped_config(RewardConfig, ["experiment=paper"]).w_drift == 0.0
    with pytest.raises(ValueError):
        shipped_config(RewardConfig, drift_scale_deg=0.0)
