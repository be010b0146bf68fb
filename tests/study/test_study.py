"""The study: its cases and config, the run of one observation mode in worker processes, its report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from pipeline.config import CONF_DIR, compose
from pipeline.errors import ConfigError, DataError
from pipeline.sim.references import make_reference_parquet
from pipeline.study.collect import Variant, study_variants, sweep_variants
from pipeline.study.config import all_cases, study_config
from pipeline.study.report import study_section, target_checks
from pipeline.study.run import deal, run_study

SUBJECT = "virtual_01"
CASES = ["SFE", "SAA-EFE", "EFE"]


def test_all_cases_are_the_papers_fifteen_in_the_presets_order():
    cases = all_cases()
    assert len(cases) == len(set(cases)) == 15
    assert cases[:4] == ["SFE", "SAA", "SEIR", "EFE"] and cases[-1] == "SFE-SAA-SEIR-EFE"
    assert compose()["study"]["cases"] == cases
    assert yaml.safe_load((CONF_DIR / "experiment" / "paper.yaml").read_text())["cases"] == cases


def test_experiment_study_runs_the_study_stages_only():
    params = compose(["experiment=study"])
    assert params["cases"] == [] and params["study"]["observations"] == ["paper", "sensor"]
    assert params["evaluate"]["controllers"] == ["td7", "none", "oracle", "classical", "predictive"]
    assert compose(["cases=[]", "study.observations=[paper,sensor]",  # nothing else differs
                    "evaluate.controllers=[td7,none,oracle,classical,predictive]"]) == params
    assert compose()["study"]["observations"] == []  # the default pipeline has no study stage


@pytest.mark.parametrize("override, message", [
    ({"observations": ["paper", "camera"]}, "study.observations"),
    ({"observations": ["paper", "paper"]}, "study.observations"),
    ({"cases": ["EFE", "EFE"]}, "study.cases"),
    ({"cases": []}, "study.cases"),
    ({"cases": ["ELBOW"]}, "ELBOW"),
    ({"workers": 0}, "study.workers"),
    ({"worker": 2}, "worker"),
])
def test_bad_study_config_is_refused_naming_the_key(override, message):
    params = compose()
    params["study"].update(override)
    with pytest.raises(ConfigError, match=message):
        study_config(params)


def test_deal_gives_every_case_once_to_non_empty_groups():
    cases = all_cases()
    for workers in (1, 2, 4, 15, 40):
        groups = deal(cases, workers)
        assert sorted(c for g in groups for c in g) == sorted(cases)
        assert len(groups) == min(workers, 15) and all(groups)
        assert max(map(len, groups)) - min(map(len, groups)) <= 1


def _summary(case: str, iqm: dict[str, dict[str, float]]) -> dict:
    return {"case": case, "statistics": {"iqm": {c: {k: {"iqm": v, "ci_low": v, "ci_high": v, "n": 1}
                                                     for k, v in m.items()} for c, m in iqm.items()}}}


def test_target_checks_single_axis_and_several_axes():
    good = _summary("EFE", {"td7": {"power_reduction_pct": 92.0, "voluntary_deviation_deg": 0.8},
                            "oracle": {"power_reduction_pct": 98.0, "voluntary_deviation_deg": 0.4},
                            "classical": {"power_reduction_pct": 90.0, "voluntary_deviation_deg": 1.0}})
    assert all(target_checks("EFE", "paper", good).values())
    assert len(target_checks("EFE", "sensor", good)) == 2  # the oracle and classical-deviation targets are the paper mode's
    short = _summary("EFE", {"td7": {"power_reduction_pct": 88.0, "voluntary_deviation_deg": 0.8},
                             "oracle": {"power_reduction_pct": 98.0, "voluntary_deviation_deg": 0.4},
                             "classical": {"power_reduction_pct": 90.0, "voluntary_deviation_deg": 1.0}})
    checks = target_checks("EFE", "paper", short)
    assert not checks["≥ classical"] and not checks["≥ 90% of oracle"] and checks["≤ 1°"]
    amplified = _summary("SAA-EFE", {"td7": {"power_reduction_pct_SAA": -3.0, "power_reduction_pct_EFE": 90.0}})
    assert target_checks("SAA-EFE", "paper", amplified) == {"no axis amplified": False}
    missing = _summary("EFE", {"td7": {"power_reduction_pct": 92.0, "voluntary_deviation_deg": 0.8}})
    assert target_checks("EFE", "sensor", missing)["≥ classical"] is None


def test_experiment_residual_is_the_study_with_the_residual_and_reward_switches_only():
    residual, study = compose(["experiment=residual"]), compose(["experiment=study"])
    env, reward = residual["sim"]["env"], residual["sim"]["env"]["reward"]
    assert (env["residual"], env["residual_scale"], env["residual_tremor_ref"]) == ("baseline", 0.1, 10.0)
    assert (reward["form"], reward["paper"]["w_drift"], reward["paper"]["unwanted_scale"]) == ("paper", 0.0, 2.5)
    assert study["sim"]["env"]["reward"]["form"] != "paper"  # the preset switches the study's reward form
    for key in ("residual", "residual_scale", "residual_tremor_ref"):
        study["sim"]["env"][key] = env[key]
    study["sim"]["env"]["reward"]["form"] = "paper"
    for key in ("w_drift", "unwanted_scale"):
        study["sim"]["env"]["reward"]["paper"][key] = reward["paper"][key]
    assert residual == study


@pytest.fixture(scope="module")
def studied(tmp_path_factory) -> tuple[Path, dict]:
    """Both observation modes of a three-case study at the tiny budgets, two workers each."""
    root = tmp_path_factory.mktemp("study")
    make_reference_parquet(root / "processed" / "reference", SUBJECT, ("shoulder_flexion", "elbow_flexion"),
                           takes=1, n_steps=96)
    params = compose(["experiment=tiny", "cases=[]", "study.observations=[paper,sensor]",
                      f"study.cases=[{','.join(CASES)}]", "evaluate.controllers=[td7,none,oracle,classical,predictive]"])
    for obs in ("paper", "sensor"):
        run_study(params, obs, root, root / "checkpoints")
    return root, params


@pytest.mark.slow
@pytest.mark.training
def test_study_writes_every_case_and_seed_of_each_mode(studied):
    root, params = studied
    seeds = params["train"]["seeds"]
    for obs in ("paper", "sensor"):
        timing = json.loads((root / "evaluation" / "study" / obs / "study.json").read_text())
        assert timing["observation"] == obs and timing["cases"] == CASES
        assert sorted(c for w in timing["workers"] for c in w["cases"]) == sorted(CASES) and len(timing["workers"]) == 2
        for case in CASES:
            for s in seeds:
                config = yaml.safe_load((root / "models" / "study" / obs / case / f"seed_{s}" / "config.yaml").read_text())
                assert config["case"] == case and config["sim"]["env"]["observation"]["mode"] == obs
            headline = json.loads((root / "metrics" / obs / f"{case}.json").read_text())
            assert set(headline) == {"td7", "oracle", "classical", "predictive"}
            assert (root / "plots" / "study" / obs / case / "td7.csv").is_file()
            assert (root / "dvclive" / "study" / obs / f"{case}.json").is_file()
    assert not any((root / "checkpoints").rglob("state.pt"))  # removed once the models are written


@pytest.mark.training
def test_baselines_are_paired_across_modes_and_the_trained_controllers_differ(studied):
    root, _ = studied
    for case in CASES:
        paper, sensor = (json.loads((root / "metrics" / obs / f"{case}.json").read_text())
                         for obs in ("paper", "sensor"))
        assert all(paper[c] == sensor[c] for c in ("oracle", "classical", "predictive"))
        assert paper["td7"]["red"] != sensor["td7"]["red"]


@pytest.mark.training
def test_study_report_has_a_row_per_case_and_controller_and_its_figures(studied, tmp_path):
    root, params = studied
    variants = study_variants(root, ["paper", "sensor"], CASES)
    text = study_section(variants, tmp_path, params["evaluate"]["controllers"])
    for case in CASES:
        for label in ("TD7, paper observation", "TD7, sensor observation", "oracle (privileged)",
                      "predictive (AR predictor, paper obs.)"):
            assert f"| {case} | {label} |" in text
    assert text.count("| SAA-EFE | TD7, paper observation | SAA ") == 1  # every tremor axis of the case
    for name in ("study_suppression.png", "study_suppression_paper.png", "study_suppression_sensor.png"):
        assert (tmp_path / name).stat().st_size > 1000
    assert "training" in text and "min wall" in text  # where the time went


@pytest.mark.training
def test_a_missing_case_is_a_clear_error(studied, tmp_path):
    root, _ = studied
    with pytest.raises(DataError, match="SFE-EFE"):
        study_variants(root, ["paper"], ["SFE", "SFE-EFE"])
    with pytest.raises(DataError, match="no sweep job"):
        sweep_variants(tmp_path)


@pytest.mark.training
def test_sweep_job_directories_group_by_observation_mode(studied, tmp_path):
    """A sweep's jobs (one case and mode each) read back as the DVC study's variants."""
    import shutil

    root, params = studied
    for n, (obs, case) in enumerate((o, c) for o in ("paper", "sensor") for c in CASES):
        job = tmp_path / str(n)
        shutil.copytree(root / "evaluation" / "study" / obs / case, job / "evaluation" / case)
        job_params = {**params, "sim": {**params["sim"], "env": {**params["sim"]["env"], "observation": {
            **params["sim"]["env"]["observation"], "mode": obs}}}}
        (job / "params.yaml").write_text(yaml.safe_dump(job_params))
    variants = sweep_variants(tmp_path)
    assert set(variants) == {"paper", "sensor"}
    for obs, v in variants.items():
        assert isinstance(v, Variant) and sorted(v.metrics) == sorted(CASES)
        assert v.metrics["EFE"] == study_variants(root, [obs], ["EFE"])[obs].metrics["EFE"]
