"""All 15 tremor cases evaluate with experiment=paper_full's settings on a reduced budget, and report."""

from __future__ import annotations

import json

import pytest
from .dummy import write_dummy_models
from .evalproject import SUBJECT, write_params

from tests.shipped import shipped_config
from pipeline.config import compose
from pipeline.evaluate import rollout
from pipeline.evaluate.config import EvaluateConfig
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.stages import evaluate as evaluate_stage
from pipeline.stages import report as report_stage


@pytest.mark.slow
def test_all_fifteen_cases_evaluate_and_report_with_paper_settings(tmp_path):
    params = compose(["experiment=paper_full"])
    assert len(params["cases"]) == 15
    params["data"]["subjects"] = [SUBJECT]
    params["evaluate"].update({"episodes_per_recording": 1, "gif_frames": 0, "bootstrap_reps": 200})  # the reduced budget
    params["train"]["seeds"] = [0]
    path = make_reference_parquet(tmp_path / "processed" / "reference", SUBJECT, ("elbow_flexion",), takes=1, n_steps=40)
    env = rollout.make_env(load_references([path]), params["sim"], "EFE", shipped_config(EvaluateConfig))
    for case in params["cases"]:  # untrained, random controllers in the trained format
        write_dummy_models(tmp_path / "models", case, env.single_observation_space.shape[0], env.f_max, seeds=[0])
    env.close()
    params_file = write_params(tmp_path, params)
    for case in params["cases"]:
        assert evaluate_stage.cli([case, "--params", str(params_file), "--root", str(tmp_path), "--no-progress"]) == 0
        m = json.loads((tmp_path / "evaluation" / case / "summary.json").read_text())
        assert set(m["controllers"]) == {"td7", "none", "oracle", "classical"}
        for axis in case.split("-"):
            assert m["controllers"]["oracle"][f"power_reduction_pct_{axis}"]["n"] == 1
    assert report_stage.cli(["--params", str(params_file), "--root", str(tmp_path)]) == 0
    report = (tmp_path / "reports" / "report.md").read_text()
    for case in params["cases"]:  # the headline names the paper's layout
        assert f"| {case} | paper | TD7 (ours) |" in report, case
    assert "Settings that differ from `experiment=paper_full` (" in report
    assert "| SFE-SAA-SEIR-EFE | **Endrei et al. 2025 (published)** | 98.8 | 59.4 | 47.5 |" in report
