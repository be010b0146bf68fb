"""The study: its cases and config, the run of one observation mode in worker processes, its report."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
import yaml

from pipeline.config import CONF_DIR, compose
from pipeline.errors import ConfigError, DataError
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env
from pipeline.study.collect import Variant, study_variants, sweep_variants
from pipeline.study.config import all_cases, study_config, study_params
from pipeline.study.report import study_section, target_checks
from pipeline.study.run import deal, run_study

SUBJECT = "virtual_01"
CASES = ["SFE", "SAA-EFE", "EFE"]


def test_all_cases_are_the_papers_fifteen_in_the_presets_order():
    cases = all_cases()
    assert len(cases) == len(set(cases)) == 15
    assert cases[:4] == ["SFE", "SAA", "SEIR", "EFE"] and cases[-1] == "SFE-SAA-SEIR-EFE"
    assert compose()["study"]["cases"] == cases
    assert yaml.safe_load((CONF_DIR / "experiment" / "paper_full.yaml").read_text())["cases"] == cases


def test_experiment_study_runs_the_study_stages_only():
    params = compose(["experiment=study"])
    assert params["cases"] == [] and params["study"]["observations"] == ["paper", "sensor"]
    assert params["evaluate"]["controllers"] == ["td7", "none", "oracle", "classical", "predictive"]
    assert compose(["cases=[]", "study.observations=[paper,sensor]",  # nothing else differs
                    "evaluate.controllers=[td7,none,oracle,classical,predictive]"]) == params
    assert compose()["study"]["observations"] == []  # the default pipeline has no study stage


def test_experiment_paper_is_the_papers_environment_through_the_study_with_the_default_agent():
    paper, default = compose(["experiment=paper"]), compose()
    env = paper["sim"]["env"]
    assert paper["cases"] == [] and paper["study"]["observations"] == ["paper"] and paper["study"]["cases"] == all_cases()
    assert paper["sim"]["exo"]["name"] == "paper" and env["reward"]["form"] == "paper"
    observation = {k: env["observation"][k] for k in ("mode", "force_history", "tremor_history", "pose_history", "slow_torque")}
    assert observation == {"mode": "paper", "force_history": 3, "tremor_history": 3, "pose_history": 2, "slow_torque": False}
    references = load_references([make_reference_parquet(Path(tempfile.mkdtemp()))])
    assert make_vector_env(references, paper["sim"], 1, case="EFE").single_observation_space.shape == (80,)
    agent = paper["agent"]
    assert (agent["per_group_replay"], agent["noise_decay"], agent["noise_type"], agent["weight_decay"]) == (True, True, "pink", 1e-7)
    for key in ("zs_dim", "critic_hidden", "actor_hidden", "lr", "discount"):  # the default agent's sizes
        assert agent[key] == default["agent"][key], key
    assert agent["bc_weight"] == 0 and paper["train"]["teacher"] == "none" and paper["train"]["steps"] == default["train"]["steps"]
    full = compose(["experiment=paper_full"])
    assert full["sim"]["env"] == env and full["agent"]["zs_dim"] == 300 and full["train"]["steps"] == 6_000_000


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


def _summary(case: str, iqm: dict[str, dict[str, float]], p_over_classical: float | None = None) -> dict:
    stats = {"iqm": {c: {k: {"iqm": v, "ci_low": v, "ci_high": v, "n": 1} for k, v in m.items()} for c, m in iqm.items()}}
    if p_over_classical is not None:
        stats["improvement"] = {"td7_over_classical": {"power_reduction_pct": {"p": p_over_classical}}}
    return {"case": case, "statistics": stats}


EFE_GOOD = {"td7": {"power_reduction_pct": 92.0, "power_reduction_pct_EFE": 92.0, "voluntary_deviation_deg": 0.8},
            "oracle": {"power_reduction_pct": 98.0, "voluntary_deviation_deg": 0.4},
            "classical": {"power_reduction_pct": 90.0, "voluntary_deviation_deg": 1.0}}


def test_target_checks_paper_observation():
    checks = target_checks("EFE", "paper", _summary("EFE", EFE_GOOD))
    assert checks == {"nothing amplified": True, "≤ 1°": True, "≥ classical": True, "≥ 90% of oracle": True}
    short = _summary("EFE", {**EFE_GOOD, "td7": {"power_reduction_pct": 88.0, "power_reduction_pct_EFE": 88.0,
                                                  "voluntary_deviation_deg": 1.2}})
    checks = target_checks("EFE", "paper", short)
    assert not checks["≥ classical"] and not checks["≥ 90% of oracle"] and not checks["≤ 1°"]
    assert "≥ 90% of oracle" not in target_checks("SAA-EFE", "paper", _summary("SAA-EFE", EFE_GOOD))  # single axes only


def test_target_checks_sensor_observation_use_the_paired_probability_and_classicals_deviation():
    checks = target_checks("EFE", "sensor", _summary("EFE", EFE_GOOD, p_over_classical=0.7))
    assert checks == {"nothing amplified": True, "≤ 1°": True, "P(> classical) ≥ 0.6": True, "deviation ≤ classical": True}
    checks = target_checks("EFE", "sensor", _summary("EFE", EFE_GOOD, p_over_classical=0.55))
    assert checks["P(> classical) ≥ 0.6"] is False  # its IQM above classical's is not enough
    assert target_checks("EFE", "sensor", _summary("EFE", EFE_GOOD))["P(> classical) ≥ 0.6"] is None  # not evaluated
    worse = _summary("EFE", {**EFE_GOOD, "classical": {"power_reduction_pct": 90.0, "voluntary_deviation_deg": 0.7}}, 0.7)
    assert target_checks("EFE", "sensor", worse)["deviation ≤ classical"] is False


def test_target_checks_any_amplified_axis_fails_the_case():
    amplified = _summary("SAA-EFE", {"td7": {"power_reduction_pct_SAA": -3.0, "power_reduction_pct_EFE": 90.0}})
    assert target_checks("SAA-EFE", "paper", amplified)["nothing amplified"] is False
    assert target_checks("SAA-EFE", "sensor", amplified)["nothing amplified"] is False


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
    assert (residual["agent"]["bc_weight"], residual["train"]["teacher"]) == (0.0, "none")  # the residual as measured
    study["agent"].update(bc_weight=0.0, use_checkpoints=True)
    study["train"].update(teacher="none", teacher_drift_weight=0.0)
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
        run_study(study_params(params), obs, root, root / "checkpoints")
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
            beyond = json.loads((root / "evaluation" / "study" / obs / "beyond" / case / "summary.json").read_text())
            assert beyond["ranges"] == "beyond" and set(beyond["statistics"]["iqm"]) == {"td7", "none", "classical", "predictive"}
            # the oracle, privileged, is not evaluated beyond the test ranges
            assert not (root / "metrics" / obs / "beyond").exists()  # DVC's metrics: the test ranges' only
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
    assert "### Beyond the test ranges" in text
    for obs in ("paper", "sensor"):
        assert variants[obs].beyond is not None and sorted(variants[obs].beyond.metrics) == sorted(CASES)
        assert f"| SAA-EFE | {obs} | " in text.split("### Beyond the test ranges")[1]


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


def test_the_authors_logged_figures_cover_all_fifteen_cases_per_tremor_axis():
    from pipeline.evaluate.report import PAPER_PUBLISHED

    assert list(PAPER_PUBLISHED) == all_cases()
    for case, figures in PAPER_PUBLISHED.items():
        assert list(figures["angle"]) == case.split("-")
        assert all(0 <= figures[k] <= 100 for k in ("torque_reduced_pct", "hand_reduced_pct", "hand_mean_reduction_pct"))
