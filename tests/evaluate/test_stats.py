"""Statistics across seeds × episodes: rliable's estimators, the stratified bootstrap, the summary."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from rliable import metrics as rly

from pipeline.evaluate import stats as S
from pipeline.evaluate.episode import seed_statistics


def test_iqm_is_rliables_and_its_interval_holds_it():
    scores = np.random.default_rng(1).normal(80.0, 10.0, size=(12, 5))  # runs × strata
    out = S.iqm(scores, reps=500, rng=np.random.default_rng(2))
    assert out["iqm"] == pytest.approx(rly.aggregate_iqm(scores), rel=1e-12)
    assert out["ci_low"] < out["iqm"] < out["ci_high"] and out["n"] == 60
    again = S.iqm(scores, reps=500, rng=np.random.default_rng(2))
    assert again == out  # an explicit generator: reproducible


def test_bootstrap_resamples_within_each_stratum():
    # every stratum constant (but different): a stratified resample always holds the same values,
    # so the interval collapses onto the IQM; pooling the strata would spread it
    scores = np.tile(np.array([10.0, 20.0, 30.0, 40.0]), (6, 1))
    out = S.iqm(scores, reps=300)
    assert out["ci_low"] == pytest.approx(out["iqm"]) and out["ci_high"] == pytest.approx(out["iqm"])
    wide = S.iqm(scores.reshape(-1, 1), reps=300)  # one stratum: the same values now vary between replicates
    assert wide["ci_high"] - wide["ci_low"] > 5.0


def test_more_runs_narrow_the_interval_and_nans_are_dropped():
    rng = np.random.default_rng(3)
    few = S.iqm(rng.normal(0, 1, (4, 3)), reps=500)
    many = S.iqm(rng.normal(0, 1, (200, 3)), reps=500)
    assert many["ci_high"] - many["ci_low"] < few["ci_high"] - few["ci_low"]
    with_nan = np.array([[1.0, 2.0], [np.nan, 4.0], [5.0, 6.0]])
    assert S.iqm(with_nan, reps=100)["n"] == 5
    assert S.iqm(np.full((3, 2), np.nan))["n"] == 0


def test_probability_of_improvement_is_rliables_with_ties():
    rng = np.random.default_rng(4)
    x = rng.integers(0, 5, size=(9, 3)).astype(float)  # many ties
    y = rng.integers(0, 5, size=(6, 3)).astype(float)
    out = S.probability_of_improvement(list(x.T), list(y.T), reps=300)
    assert out["p"] == pytest.approx(rly.probability_of_improvement(x, y), rel=1e-12)
    assert out["ci_low"] <= out["p"] <= out["ci_high"] and out["strata"] == 3
    # the vectorised replicate statistic is rliable's on any one sample
    assert S._pairwise_greater(x.T, y.T).mean() == pytest.approx(rly.probability_of_improvement(x, y), rel=1e-12)


def test_probability_of_improvement_extremes():
    better = [np.array([5.0, 6.0, 7.0])] * 2
    worse = [np.array([1.0, 2.0])] * 2
    assert S.probability_of_improvement(better, worse, reps=200)["p"] == 1.0
    assert S.probability_of_improvement(worse, better, reps=200)["ci_high"] == 0.0
    assert S.probability_of_improvement(better, better, reps=200)["p"] == 0.5


def test_performance_profile_counts_runs_above_each_threshold():
    scores = np.array([[10.0, 50.0], [60.0, 90.0]])
    taus = np.array([0.0, 10.0, 55.0, 95.0])
    profile, band = S.performance_profile(scores, taus, reps=200)
    np.testing.assert_allclose(profile, [1.0, 0.75, 0.5, 0.0])
    assert band.shape == (2, 4) and np.all(band[0] <= profile + 1e-12) and np.all(profile <= band[1] + 1e-12)


def _rows() -> pd.DataFrame:
    """Synthetic episode rows: TD7 (3 seeds) removes more power with less deviation than classical."""
    rng = np.random.default_rng(5)
    rows = []
    for recording in ("a", "b", "c"):
        for episode in range(4):
            for ctrl, seeds, power, dev in (("td7", (0, 1, 2), 90.0, 0.5), ("classical", (None,), 80.0, 1.0),
                                            ("none", (None,), 0.0, 0.4), ("predictive", (None,), 95.0, 0.8)):
                for seed in seeds:
                    rows.append({"controller": ctrl, "train_seed": seed, "recording": recording, "episode": episode,
                                 "power_reduction_pct_EFE": power + (seed or 0) + rng.normal(0, 1),
                                 "power_reduction_pct": power + (seed or 0) + rng.normal(0, 1),
                                 "voluntary_deviation_deg": dev + 0.01 * rng.normal(), "hand_tremor_reduction_pct": 1.0,
                                 "off_axis_torque_mean_nm": 0.0, "force_mean_n": 1.0})
    return pd.DataFrame(rows)


def test_seed_statistics_cover_seeds_episodes_and_both_directions():
    st = seed_statistics(_rows(), "EFE", reps=300, seed=0)
    assert st["iqm"]["td7"]["power_reduction_pct_EFE"]["n"] == 3 * 4 * 3  # seeds × episodes × recordings
    assert st["iqm"]["classical"]["power_reduction_pct_EFE"]["n"] == 4 * 3
    # one tremor axis: the mean over axes is that axis, with one interval
    assert st["iqm"]["td7"]["power_reduction_pct"] == st["iqm"]["td7"]["power_reduction_pct_EFE"]
    imp = st["improvement"]["td7_over_classical"]
    assert imp["power_reduction_pct"]["p"] == 1.0
    assert imp["voluntary_deviation_deg"]["p"] == 1.0  # lower deviation counts as an improvement
    assert st["improvement"]["td7_over_none"]["voluntary_deviation_deg"]["p"] == 0.0
    better_base = st["improvement"]["td7_over_predictive"]  # a residual's paper-mode base
    assert better_base["power_reduction_pct"]["p"] < 0.1 and better_base["voluntary_deviation_deg"]["p"] == 1.0
    medians = st["seed_medians"]["power_reduction_pct_EFE"]
    assert list(medians) == ["0", "1", "2"] and medians["0"] < medians["1"] < medians["2"]
    assert st["strata"] == "recording" and st["bootstrap_reps"] == 300


def test_sorted_pair_count_equals_comparing_every_pair():
    rng = np.random.default_rng(6)
    for _ in range(50):
        x = rng.integers(-3, 4, size=(4, rng.integers(1, 9))) * 0.37  # ties within and across the samples
        y = rng.integers(-3, 4, size=(4, rng.integers(1, 9))) * 0.37
        diff = x[:, :, None] - y[:, None, :]
        brute = (diff > 0).mean(axis=(1, 2)) + 0.5 * (diff == 0).mean(axis=(1, 2))
        np.testing.assert_allclose(S._pairwise_greater(x, y), brute, rtol=0, atol=1e-12)
