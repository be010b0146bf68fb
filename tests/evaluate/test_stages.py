"""The evaluate and report stages end to end on a tiny project, and their bad-input errors."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest
from .evalproject import SEEDS, TRAINING_STEPS_PER_S, small_params, write_params

from tests.shipped import shipped_config
from pipeline.stages import evaluate as evaluate_stage
from pipeline.stages import report as report_stage


def test_evaluate_writes_metrics_episodes_and_plots(evaluated):
    m = json.loads((evaluated / "evaluation" / "EFE" / "summary.json").read_text())
    assert set(m["controllers"]) == {"td7", "none", "oracle", "classical"}
    assert m["train_seeds"] == list(SEEDS)
    assert m["ranges"] == "test" and m["episodes_per_recording"] == 2 and len(m["recordings"]) == 2
    none, oracle = m["controllers"]["none"], m["controllers"]["oracle"]
    # zero force removes nothing and leaves the arm where the tremor puts it
    assert none["power_reduction_pct_EFE"]["median"] == pytest.approx(0.0, abs=1e-6)
    assert none["off_axis_torque_mean_nm"]["median"] == 0.0
    assert oracle["power_reduction_pct_EFE"]["median"] > 50.0
    for key in ("median", "q1", "q3", "mean", "worst5", "n"):
        assert key in oracle["voluntary_deviation_deg"]
    assert set(oracle["paper"]) >= {"torque_reduced_pct", "hand_reduced_pct", "hand_mean_reduction_pct", "angle_reduction_pct_EFE"}
    eps = pd.read_csv(evaluated / "evaluation" / "EFE" / "episodes.csv")
    # TD7 once per training seed, each baseline once: (2 seeds + 3) × 2 episodes × 2 recordings
    assert len(eps) == (len(SEEDS) + 3) * 2 * 2 and set(eps["movement"]) == {"shoulder_flexion", "elbow_flexion"}
    td7 = eps[eps["controller"] == "td7"]
    assert sorted(set(td7["train_seed"].astype(int))) == list(SEEDS) and eps.loc[eps["controller"] != "td7", "train_seed"].isna().all()
    assert m["controllers"]["td7"]["power_reduction_pct_EFE"]["n"] == len(SEEDS) * 2 * 2
    # the DVC metrics: the headline IQMs under short names, and the training speed
    compact = json.loads((evaluated / "metrics" / "EFE.json").read_text())
    assert set(compact) == {"td7", "oracle", "classical"} and set(compact["oracle"]) == {"red", "dev"}
    assert compact["td7"]["sps"] == TRAINING_STEPS_PER_S
    iqm = m["statistics"]["iqm"]
    for ctrl in compact:
        assert compact[ctrl]["red"] == pytest.approx(iqm[ctrl]["power_reduction_pct"]["iqm"], abs=0.006)
        assert compact[ctrl]["dev"] == pytest.approx(iqm[ctrl]["voluntary_deviation_deg"]["iqm"], abs=6e-4)
    assert set(m["statistics"]["improvement"]) == {"td7_over_classical", "td7_over_none"}
    assert set(m["statistics"]["seed_medians"]["power_reduction_pct_EFE"]) == {str(s) for s in SEEDS}
    axis = pd.read_csv(evaluated / "evaluation" / "EFE" / "tremor_axis.csv")
    assert list(axis.columns) == ["step", "t_s", "reference_deg", "td7_deg", "none_deg", "oracle_deg", "classical_deg"]
    # every plotted series has the columns dvc.yaml's plot definition names (x: t_s, y: tremor_axis_deg)
    for name in ("td7", "none", "oracle", "classical"):
        series = pd.read_csv(evaluated / "plots" / "EFE" / f"{name}.csv")
        assert {"t_s", "tremor_axis_deg"} <= set(series.columns)
        assert (series["tremor_axis_deg"] == series["EFE_deg"]).all()
    assert sorted(p.name for p in (evaluated / "plots" / "EFE").iterdir()) == ["classical.csv", "none.csv", "oracle.csv", "td7.csv"]


def test_report_writes_markdown_figures_and_summary(evaluated):
    text = (evaluated / "reports" / "report.md").read_text()
    # the header states the configuration and what differs from experiment=paper_full
    for fragment in ("actuator layout: **cuff**", "observation: **paper**", "agent: **td7_budget**",
                     f"training seeds: {list(SEEDS)}", "reward: form relative, w_suppression 1.0", "code revision: `",
                     "| `sim.exo.name` | cuff | paper |", "| `train.steps` | 120000 | 6000000 |"):
        assert fragment in text, fragment
    assert "| EFE | cuff | TD7 (ours) | EFE " in text  # the headline names the layout
    assert "| EFE | TD7 over classical (DOB + AR predictor) |" in text and "| EFE | TD7 over no exoskeleton |" in text
    assert "model-facts" not in text and "../shared" not in text
    assert "| EFE | **Endrei et al. 2025 (published)** | 99.5 | 65.4 | 80.1 | EFE 74.2 |" in text
    assert "oracle (privileged)" in text and "classical (DOB + AR predictor)" in text
    for png in ("suppression_per_case.png", "per_movement_EFE.png", "trajectory_EFE.png"):
        assert (evaluated / "reports" / png).stat().st_size > 5000
        assert f"]({png})" in text
    assert "performance_profile.png" in text and (evaluated / "reports" / "performance_profile.png").stat().st_size > 5000
    assert not (evaluated / "metrics" / "summary.json").exists()


def test_case_that_was_not_trained_is_a_clear_error(project, tmp_path, capsys):
    params = write_params(tmp_path, small_params())
    rc = evaluate_stage.cli(["SAA", "--params", str(params), "--root", str(project), "--no-progress"])
    assert rc == 2
    assert "models/SAA/seed_0/controller.pt: no trained controller for case 'SAA', training seed 0" in capsys.readouterr().err
    assert not (project / "metrics" / "SAA.json").exists()


def test_missing_reference_file_is_a_clear_error(project, tmp_path, capsys):
    root = tmp_path / "p"
    shutil.copytree(project / "models", root / "models")
    params = small_params()
    params["data"]["subjects"] = params["train"]["subjects"] = ["nobody"]
    rc = evaluate_stage.cli(["EFE", "--params", str(write_params(tmp_path, params)), "--root", str(root), "--no-progress"])
    assert rc == 2
    assert "processed/reference/nobody.parquet: reference file not found" in capsys.readouterr().err
    assert not (root / "metrics").exists()


def test_model_for_another_observation_size_is_a_clear_error(project, tmp_path, capsys):
    from .dummy import write_dummy_model

    root = tmp_path / "p"
    shutil.copytree(project / "processed", root / "processed")
    for seed in SEEDS:
        write_dummy_model(root / "models", "EFE", obs_dim=33, f_max=[20, 20, 40, 40, 40, 40, 40], seed=seed)
    rc = evaluate_stage.cli(["EFE", "--params", str(write_params(tmp_path, small_params())), "--root", str(root), "--no-progress"])
    assert rc == 2
    assert "model expects observations of size 33" in capsys.readouterr().err


def test_model_of_another_case_is_a_clear_error(project, tmp_path, capsys):
    root = tmp_path / "p"
    shutil.copytree(project, root)
    shutil.copytree(root / "models" / "EFE", root / "models" / "SAA")
    rc = evaluate_stage.cli(["SAA", "--params", str(write_params(tmp_path, small_params())), "--root", str(root), "--no-progress"])
    assert rc == 2
    assert "trained for case 'EFE', not 'SAA'" in capsys.readouterr().err


def test_unknown_case_name_and_unknown_config_key_are_clear_errors(project, tmp_path, capsys):
    params = write_params(tmp_path, small_params())
    assert evaluate_stage.cli(["ELBOW", "--params", str(params), "--root", str(project)]) == 2
    assert "case 'ELBOW'" in capsys.readouterr().err
    bad = small_params()
    bad["evaluate"]["episodes"] = 3
    assert evaluate_stage.cli(["EFE", "--params", str(write_params(tmp_path, bad)), "--root", str(project)]) == 2
    assert "episodes" in capsys.readouterr().err


def test_report_of_a_case_that_was_not_evaluated_is_a_clear_error(evaluated, tmp_path, capsys):
    params = small_params()
    params["cases"] = ["EFE", "SAA"]
    rc = report_stage.cli(["--params", str(write_params(tmp_path, params)), "--root", str(evaluated)])
    assert rc == 2
    assert "evaluation/SAA/summary.json: not found: case 'SAA' was not evaluated" in capsys.readouterr().err


PATIENT = {"subject": "p1", "axes": ["SFE", "EFE"], "dominant_hz": 5.4,
           "joints": {"SFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.3, "torque_peak_nm": 6.0},
                      "EFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.5, "torque_peak_nm": 2.0}}}


def _patient_project(project, root):
    """``project``'s references with patient p1's tremor document, params on it (case auto, the
    generic-trained baseline evaluated beside TD7) and dummy models for both."""
    from pipeline.evaluate import rollout
    from pipeline.evaluate.config import EvaluateConfig
    from .dummy import write_dummy_model
    from pipeline.sim.references import load_references

    shutil.copytree(project / "processed", root / "processed")
    doc = {**PATIENT, "band_hz": [3.0, 13.0], "spectrum": {"frequency_hz": [0.0, 10.0], "psd_deg2_per_hz": {}},
           "recordings": []}
    doc["joints"] = {j: {**e, "tremor": True, "status": "tremor", "dominant_hz": 5.4, "harmonic_ratio": 0.1,
                         "amplitude_deg": 1.0, "amplitude_p10_deg": 0.8, "amplitude_p90_deg": 1.2,
                         "torque_amplitude_nm": 1.0} for j, e in PATIENT["joints"].items()}
    (root / "processed" / "tremor").mkdir()
    (root / "processed" / "tremor" / "p1.json").write_text(json.dumps(doc))
    params = small_params(controllers=["td7", "td7_generic", "none"])
    params["cases"] = ["auto"]
    params["sim"]["tremor"].update({"source": "patient", "patient": "p1", "patient_dir": str(root / "processed" / "tremor")})
    refs = load_references(root / "processed" / "reference" / "virtual_01.parquet")
    env = rollout.make_env(refs, params["sim"], "auto", shipped_config(EvaluateConfig))
    for seed in SEEDS:
        for variant in ("", "generic"):
            write_dummy_model(root / "models", "auto", env.single_observation_space.shape[0], env.f_max, seed=seed,
                              variant=variant)
    env.close()
    return params


def test_case_auto_is_evaluated_on_the_patients_axes_beside_the_generic_trained_controller(project, tmp_path):
    root = tmp_path / "p"
    params = write_params(tmp_path, _patient_project(project, root))
    assert evaluate_stage.cli(["auto", "--params", str(params), "--root", str(root), "--no-progress"]) == 0
    m = json.loads((root / "evaluation" / "auto" / "summary.json").read_text())
    assert m["case"] == "auto" and m["axes"] == "SFE-EFE" and m["tremor"] == {"source": "patient", "patient": "p1"}
    assert set(m["controllers"]) == {"td7", "td7_generic", "none"}
    assert {"power_reduction_pct_SFE", "power_reduction_pct_EFE"} <= set(m["statistics"]["iqm"]["td7_generic"])
    assert set(m["statistics"]["improvement"]) == {"td7_over_none", "td7_over_td7_generic"}
    assert set(m["statistics"]["seed_medians_td7_generic"]["power_reduction_pct"]) == {str(s) for s in SEEDS}
    eps = pd.read_csv(root / "evaluation" / "auto" / "episodes.csv")
    assert set(eps["case"]) == {"SFE-EFE"}
    generic = eps[eps["controller"] == "td7_generic"]
    assert sorted(set(generic["train_seed"].astype(int))) == list(SEEDS)
    # paired episodes, different controllers: the free twin is the same, the controlled arm is not
    td7 = eps[eps["controller"] == "td7"].reset_index(drop=True)
    generic = generic.reset_index(drop=True)
    assert (td7["voluntary_deviation_free_deg"] == generic["voluntary_deviation_free_deg"]).all()
    assert not (td7["power_reduction_pct"] == generic["power_reduction_pct"]).all()
    compact = json.loads((root / "metrics" / "auto.json").read_text())
    assert set(compact) == {"td7", "td7_generic"}
    assert (root / "plots" / "auto" / "td7_generic.csv").exists()
    assert list(pd.read_csv(root / "evaluation" / "auto" / "tremor_axis.csv").columns)[2] == "reference_deg"

    assert report_stage.cli(["--params", str(params), "--root", str(root)]) == 0
    text = (root / "reports" / "report.md").read_text()
    assert "| SFE-EFE | cuff | TD7 (ours) | SFE " in text  # the headline names the axes case auto stood for
    assert "#### p1: the controller trained on its tremor against one trained on the generic ranges" in text
    assert "Case auto = SFE-EFE, test ranges around p1's tremor" in text
    assert "| TD7 trained on p1's tremor | " in text and "| TD7 trained on the generic ranges | " in text
    assert "Probability that the patient-trained controller does better on a paired episode" in text
    assert "Each training seed's median (tremor-band power removed % / voluntary deviation °): TD7 trained on p1's" in text


def test_case_auto_without_a_patients_tremor_and_a_missing_generic_model_are_clear_errors(project, tmp_path, capsys):
    root = tmp_path / "p"
    params = _patient_project(project, root)
    generic = dict(params, sim={**params["sim"], "tremor": {**params["sim"]["tremor"], "source": "generic"}})
    assert evaluate_stage.cli(["auto", "--params", str(write_params(tmp_path, generic)), "--root", str(root)]) == 2
    assert "case 'auto': case 'auto' needs sim.tremor.source: patient" in capsys.readouterr().err
    shutil.rmtree(root / "models" / "auto" / "generic" / "seed_1")
    assert evaluate_stage.cli(["auto", "--params", str(write_params(tmp_path, params)), "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert "models/auto/generic/seed_1/controller.pt: no trained controller for case 'auto', training seed 1" in err
    assert "generic-trained controller" in err and not (root / "metrics" / "auto.json").exists()
