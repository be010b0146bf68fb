"""Training curves from dvclive logs: reading, the plateau rule, the figure."""

from __future__ import annotations

import shutil

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pipeline.errors import DataError
from pipeline.evaluate import curves as C

STEPS = np.arange(8_000, 480_001, 4_000)
PLATEAU = 200_000  # the synthetic curves rise linearly to here, then stay flat


def _write_tsv(path: Path, name: str, steps: np.ndarray, values: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"step": steps, name: values}).to_csv(path, sep="\t", index=False)


def _suppression(seed: int) -> np.ndarray:
    """-50 % rising to 85 + seed % at PLATEAU, then flat with ±0.2 pp ripple."""
    top = 85.0 + seed
    rise = -50.0 + (top + 50.0) * np.clip(STEPS / PLATEAU, 0.0, 1.0)
    return rise + 0.2 * np.sin(STEPS / 7_000.0 + seed)


def make_live(root: Path, case: str = "SAA-EFE", seeds=(0, 1, 2)) -> Path:
    """``root/dvclive/<case>/seed_<s>/plots/metrics/train/...`` as the train stage writes it."""
    live = root / "dvclive"
    for seed in seeds:
        metrics = live / case / f"seed_{seed}" / "plots" / "metrics"
        for k, axis in enumerate(case.split("-")):
            _write_tsv(metrics / C.SUPPRESSION_METRIC / f"{axis}.tsv", axis, STEPS, _suppression(seed) - 2.0 * k)
            _write_tsv(metrics / C.DEVIATION_METRIC / f"{axis}.tsv", axis, STEPS,
                       np.full(STEPS.size, 0.5 + 0.1 * seed + 0.3 * k))
        _write_tsv(metrics / "train" / "return.tsv", "return", STEPS, np.zeros(STEPS.size))
    return live


def test_reads_each_seed_mean_suppression_and_worst_axis_deviation(tmp_path):
    curves = C.read_case(make_live(tmp_path), "SAA-EFE")
    assert curves.seeds == [0, 1, 2] and curves.last_step == 480_000
    last = curves.suppression_pct.loc[480_000]
    np.testing.assert_allclose(last.to_numpy(), [_suppression(s)[-1] - 1.0 for s in (0, 1, 2)])  # mean of axes
    np.testing.assert_allclose(curves.deviation_deg.loc[480_000].to_numpy(), [0.8, 0.9, 1.0])  # worst axis
    assert curves.median_suppression().loc[480_000] == pytest.approx(_suppression(1)[-1] - 1.0)


def test_plateau_is_where_the_synthetic_median_stops_rising(tmp_path):
    curves = C.read_case(make_live(tmp_path), "SAA-EFE")
    step = C.plateau_step(curves.median_suppression())
    # the linear rise gains 2.5 pp per logged point: the plateau lies within the last point of the rise
    assert PLATEAU - 2 * 4_000 <= step <= PLATEAU + 2 * 4_000


def test_plateau_rule_on_hand_made_curves():
    steps = np.arange(1, 11) * 1_000
    flat_then_late_gain = pd.Series([10, 50, 80, 80, 80, 80, 80, 80, 80, 82.5], index=steps, dtype=float)
    assert C.plateau_step(flat_then_late_gain, tolerance=1.0, window=1) == 10_000  # 2.5 pp gain at the end counts
    assert C.plateau_step(flat_then_late_gain, tolerance=3.0, window=1) == 3_000
    dip_and_recover = pd.Series([10, 50, 80, 60, 80.5, 80, 79, 80, 80, 80], index=steps, dtype=float)
    assert C.plateau_step(dip_and_recover, tolerance=1.0, window=1) == 3_000
    assert C.plateau_step(pd.Series(dtype=float)) is None


def test_figure_and_sentence_mark_the_default_budget(tmp_path):
    curves = C.read_case(make_live(tmp_path, "EFE"), "EFE")
    path = tmp_path / "training_curves_EFE.png"
    C.figure_training_curves(curves, path, default_steps=120_000)
    assert path.stat().st_size > 5_000
    line = C.plateau_sentence(curves, default_steps=120_000)
    assert "default budget (120,000 steps)" in line and "3 seed(s)" in line
    assert "default budget" not in C.plateau_sentence(curves, default_steps=480_000)


def test_case_without_logs_is_none_and_a_broken_log_names_its_file(tmp_path):
    live = make_live(tmp_path, "EFE")
    assert C.read_case(live, "SFE") is None
    broken = live / "EFE" / "seed_1" / "plots" / "metrics" / C.SUPPRESSION_METRIC / "EFE.tsv"
    broken.write_text("time\tvalue\tother\n1\t2\t3\n")
    with pytest.raises(DataError, match="seed_1.*EFE.tsv.*expected columns"):
        C.read_case(live, "EFE")
    broken.unlink()
    with pytest.raises(DataError, match="missing"):
        C.read_case(live, "EFE")
    for seed_dir in (live / "EFE").iterdir():  # a budget shorter than an episode: seeds, no curves
        shutil.rmtree(seed_dir / "plots")
    assert C.read_case(live, "EFE") is None
    text = C.training_section(live, ["EFE"], tmp_path)
    assert "Case EFE: no training episode ended within the budget" in text


def test_report_stage_carries_the_training_curves_of_a_logged_case(evaluated, tmp_path):
    import shutil

    from pipeline.stages import report as report_stage

    root = tmp_path / "project"
    shutil.copytree(evaluated, root)
    assert "## Training curves" not in (root / "reports" / "report.md").read_text()  # no curves logged there
    make_live(root, "EFE")
    assert report_stage.cli(["--params", str(root / "params.yaml"), "--root", str(root)]) == 0
    text = (root / "reports" / "report.md").read_text()
    assert "## Training curves" in text and "](training_curves_EFE.png)" in text
    assert "default budget (120,000 steps)" in text  # the synthetic run is 480k steps long
    assert (root / "reports" / "training_curves_EFE.png").stat().st_size > 5_000


def test_budget_preset_is_the_default_run_four_times_longer():
    """experiment=budget differs from the default only in the budget and fields that do not change
    what is computed, and its noise does not decay with the budget: its first 120k steps are the
    default run's, so its curve shows both budgets."""
    from pipeline.config import compose
    from pipeline.evaluate.provenance import differences
    from pipeline.train.config import RESUMABLE_FIELDS

    default, budget = compose(), compose(["experiment=budget"])
    assert budget["train"]["steps"] == 4 * default["train"]["steps"]
    assert budget["cases"] == ["EFE"] and budget["train"]["seeds"] == [0, 1, 2]
    assert budget["agent"]["noise_decay"] is False
    changed = {key for key, _, _ in differences(budget, default)}
    assert changed <= {f"train.{f}" for f in RESUMABLE_FIELDS - {"log_every"}} | {"cases"}
