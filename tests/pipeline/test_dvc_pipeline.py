"""The pipeline as a user drives it through DVC, each test on a throw-away copy of the
project: reproduce, rerun nothing when nothing changed, rerun only what a change touches, add a
patient, survive a bad subject, round-trip through a remote, run experiments through Hydra.

What ``dvc repro`` reproduces is conftest.REPRO_TARGETS (the data stages until training and
evaluation run with the smoke budgets). Run with ``nice pytest tests/pipeline -s`` to see timings.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from ._dvc_project import Project, data_stages, stages_of

from pipeline.config import compose
from pipeline.imu.virtual_subject import generate_subject
from pipeline.io import read_parquet_metadata

pytestmark = [pytest.mark.slow, pytest.mark.dvc, pytest.mark.timeout(900)]

SHIPPED = "virtual_01"


def assert_outputs(project: Project, subject: str) -> None:
    for stage in ("imu", "orientation", "reference"):
        path = project.root / "processed" / stage / f"{subject}.parquet"
        assert path.is_file(), f"{path} missing"
    reference = pd.read_parquet(project.root / "processed" / "reference" / f"{subject}.parquet")
    assert len(reference) > 0 and set(reference["subject"]) == {subject}


def test_repro_then_noop(project: Project):
    first = project.repro()
    assert data_stages(first.ran) == stages_of(SHIPPED), first
    assert_outputs(project, SHIPPED)
    if project.full_pipeline:
        assert {"train@EFE", "evaluate@EFE", "report"} <= first.ran, first

    second = project.repro()
    print(f"\ndvc repro: first {first.seconds:.1f} s, second (no-op) {second.seconds:.1f} s")
    assert second.ran == set(), second
    assert data_stages(second.skipped) == stages_of(SHIPPED), second
    status = project.dvc("status", *project.targets)
    assert "Data and pipelines are up to date" in status.output, status


def test_fusion_change_reruns_from_fuse_reference_change_only_reference(reproduced: Project):
    reproduced.set_param("fusion.gyro_noise", 0.006)
    after_fusion = reproduced.repro()
    assert data_stages(after_fusion.ran) == {f"fuse@{SHIPPED}", f"reference@{SHIPPED}"}, after_fusion
    assert f"ingest@{SHIPPED}" in after_fusion.skipped, after_fusion
    meta = read_parquet_metadata(reproduced.root / "processed" / "orientation" / f"{SHIPPED}.parquet")
    assert meta["fusion"]["gyro_noise"] == 0.006

    reproduced.set_param("reference.lowpass_hz", 6.0)
    after_reference = reproduced.repro()
    assert data_stages(after_reference.ran) == {f"reference@{SHIPPED}"}, after_reference
    assert {f"ingest@{SHIPPED}", f"fuse@{SHIPPED}"} <= after_reference.skipped, after_reference
    print(f"\nrerun after a fusion change {after_fusion.seconds:.1f} s, "
          f"after a reference change {after_reference.seconds:.1f} s")


def test_evaluation_change_reruns_only_evaluate(reproduced: Project):
    if not reproduced.full_pipeline:
        pytest.skip("REPRO_TARGETS covers only the data stages (train/evaluate not in the tested pipeline yet)")
    params = reproduced.params()["evaluate"]
    reproduced.set_param("evaluate.episodes_per_recording", params["episodes_per_recording"] + 1)
    result = reproduced.repro()
    assert {s.split("@")[0] for s in result.ran} <= {"evaluate", "report"} and "evaluate@EFE" in result.ran, result


def test_new_patient_runs_only_its_data_stages(reproduced: Project):
    generate_subject(reproduced.root / "raw" / "virtual_02", seed=2)
    reproduced.set_subjects([SHIPPED, "virtual_02"])
    result = reproduced.repro()
    assert data_stages(result.ran) == stages_of("virtual_02"), result
    assert "tremor@virtual_02" in result.ran and "tremor@virtual_01" in result.skipped, result
    assert stages_of(SHIPPED) <= result.skipped, result
    assert_outputs(reproduced, "virtual_02")
    if reproduced.full_pipeline:
        assert "train@EFE" in result.ran, result  # its input (processed/reference) changed
    print(f"\nnew patient: {result.seconds:.1f} s")


@pytest.mark.shared
def test_paper_recordings_as_a_patient(reproduced: Project, endrei_dir):
    # What `make import-endrei` runs.
    reproduced.run("python", "-m", "pipeline.imu.endrei", "--src", endrei_dir, "--out", "raw/endrei2025")
    reproduced.set_subjects([SHIPPED, "endrei2025"])
    result = reproduced.repro()
    assert data_stages(result.ran) == stages_of("endrei2025"), result
    assert_outputs(reproduced, "endrei2025")
    path = reproduced.root / "processed" / "reference" / "endrei2025.parquet"
    assert read_parquet_metadata(path)["source"] == "truth"
    assert pd.read_parquet(path)["recording"].nunique() == 8
    print(f"\nEndrei et al. recordings: {result.seconds:.1f} s")


def test_bad_subject_fails_alone_keep_going_finishes_the_rest(project: Project):
    bad = project.root / "raw" / "virtual_bad"
    generate_subject(bad, seed=3)
    corrupt = bad / "elbow_flexion_2.csv"
    lines = corrupt.read_text().splitlines()
    cells = lines[100].split(",")
    cells[3] = "0.1.2x"
    lines[100] = ",".join(cells)
    corrupt.write_text("\n".join(lines) + "\n")
    project.set_subjects(["virtual_bad", SHIPPED])

    result = project.repro("--keep-going", check=False)
    assert result.returncode != 0, result
    assert "ingest@virtual_bad" in result.ran, result
    assert "raw/virtual_bad/elbow_flexion_2.csv: line 101" in result.output, result
    assert "not a number '0.1.2x'" in result.output, result
    assert data_stages(result.ran) >= stages_of(SHIPPED), result
    assert_outputs(project, SHIPPED)
    assert not list((project.root / "processed").rglob("virtual_bad*")), "partial output of the bad subject"


def test_remote_push_clone_pull_is_a_noop(reproduced: Project, tmp_path):
    remote = tmp_path / "remote"
    reproduced.dvc("remote", "add", "-d", "local", remote)
    reproduced.commit("local remote")
    pushed = reproduced.dvc("push")
    assert any(remote.rglob("*")) and "pushed" in pushed.output, pushed

    clone = Project(tmp_path / "clone", reproduced.env, reproduced.targets)
    reproduced.run("git", "clone", "-q", reproduced.root, clone.root)
    assert not (clone.root / "processed" / "reference" / f"{SHIPPED}.parquet").exists()
    clone.dvc("pull", *(("--with-deps", *clone.targets) if clone.targets else ()))
    for stage in ("imu", "orientation", "reference"):
        name = f"processed/{stage}/{SHIPPED}.parquet"
        assert (clone.root / name).read_bytes() == (reproduced.root / name).read_bytes(), name
    status = clone.dvc("status", *clone.targets)
    assert "Data and pipelines are up to date" in status.output, status
    again = clone.repro()
    assert again.ran == set(), again


def test_exp_run_with_hydra_override(reproduced: Project):
    # DVC recomposes params.yaml from conf/ with the -S overrides only: repeat experiment=smoke.
    sets = [arg for o in ("experiment=smoke", "fusion.gyro_noise=0.006") for arg in ("-S", o)]
    result = reproduced.dvc("exp", "run", *sets, *reproduced.targets)
    assert reproduced.params()["fusion"]["gyro_noise"] == 0.006
    assert data_stages(result.ran) == {f"fuse@{SHIPPED}", f"reference@{SHIPPED}"}, result
    assert f"ingest@{SHIPPED}" in result.skipped, result
    shown = reproduced.dvc("exp", "show", "--csv")
    assert "0.006" in shown.output, shown
    print(f"\ndvc exp run: {result.seconds:.1f} s")


def test_exp_run_rejects_a_typo_before_any_stage(project: Project):
    before = (project.root / "params.yaml").read_text()
    result = project.dvc("exp", "run", "-S", "fusion.no_such_key=1", *project.targets, check=False)
    assert result.returncode != 0, result
    assert "Could not override 'fusion.no_such_key'" in result.output, result
    assert "Key 'no_such_key' is not in struct" in result.output, result
    assert result.ran == set(), result
    assert (project.root / "params.yaml").read_text() == before
    assert not (project.root / "processed").exists()


def test_same_config_and_seed_give_identical_models_and_metrics(reproduced: Project):
    """Determinism on CPU: retraining and re-evaluating from scratch reproduces every figure exactly."""
    import torch

    if not reproduced.full_pipeline:
        pytest.skip("REPRO_TARGETS covers only the data stages")
    root = reproduced.root
    metrics_before = _measured(root)
    seeds = reproduced.params()["train"]["seeds"]
    actors = [root / "models" / "EFE" / f"seed_{s}" / "actor.pt" for s in seeds]
    weights_before = [torch.load(a) for a in actors]
    result = reproduced.repro("--force", "--single-item", "train@EFE")
    assert "train@EFE" in result.ran, result
    for actor, before in zip(actors, weights_before):
        after = torch.load(actor)
        assert before.keys() == after.keys()
        assert all(torch.equal(before[k], after[k]) for k in before), actor
    reproduced.repro("--force", "--single-item", "evaluate@EFE")
    assert _measured(root) == metrics_before


def _measured(root: Path) -> tuple[dict, dict]:
    """The evaluation's figures (headline and full summary), less the training speed: a wall-clock
    figure that a retrain cannot reproduce."""
    headline = json.loads((root / "metrics" / "EFE.json").read_text())
    summary = json.loads((root / "evaluation" / "EFE" / "summary.json").read_text())
    headline["td7"].pop("sps", None)
    summary["headline"]["td7"].pop("sps", None)
    summary.pop("training_steps_per_s", None)
    return headline, summary


def test_training_summary_and_per_seed_curves_show_without_errors(reproduced: Project):
    """Each seed's training curves are DVC plots (``dvc plots show``); the compact summary is beside them."""
    import json

    if not reproduced.full_pipeline:
        pytest.skip("REPRO_TARGETS covers only the data stages")
    seeds = reproduced.params()["train"]["seeds"]
    summary = json.loads((reproduced.root / "dvclive" / "EFE.json").read_text())
    assert summary["n_seeds"] == len(seeds) and summary["step"] == reproduced.params()["train"]["steps"], summary
    plots = json.loads(reproduced.dvc("plots", "show", "--json", "--split").output)
    assert not plots.get("errors"), plots["errors"]
    for seed in seeds:
        assert f"dvclive/EFE/seed_{seed}/plots/metrics/train/updates.tsv" in plots["data"], sorted(plots["data"])


def test_interrupted_training_leaves_no_corrupt_output_and_resumes(reproduced: Project):
    """SIGINT (Ctrl-C) during `dvc repro` of training: no model left half-written; a rerun resumes."""
    import os
    import signal
    import subprocess
    import time

    if not reproduced.full_pipeline:
        pytest.skip("REPRO_TARGETS covers only the data stages")
    root = reproduced.root
    reproduced.set_param("train.steps", 16000)  # long enough to be interrupted after a checkpoint (≈ 15 s)
    state = root / "checkpoints" / "EFE" / "state.pt"
    env = {**reproduced.env, "PYTHONPATH": str(root)}
    # SIGINT's default action in the child, as in a terminal: a runner that starts the tests in the
    # background (SIGINT ignored, which exec inherits) must not make the training deaf to Ctrl-C
    proc = subprocess.Popen(["dvc", "repro", "train@EFE"], cwd=root, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 300
    while not state.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None, f"training ended before it could be interrupted:\n{proc.communicate()[0]}"
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends to the foreground group
    output = proc.communicate(timeout=120)[0]
    assert proc.returncode != 0, output
    assert not (root / "models" / "EFE").exists(), "a half-trained model was left behind"
    assert not list(state.parent.glob("*.tmp")), "a temporary checkpoint file was left behind"

    resumed = reproduced.repro("--single-item", "train@EFE")
    assert "resumed from" in resumed.output, resumed
    for seed in reproduced.params()["train"]["seeds"]:
        assert (root / "models" / "EFE" / f"seed_{seed}" / "controller.pt").is_file()
    assert not state.parent.exists(), "the training state outlives the finished model"


def test_exp_run_study_trains_each_observation_mode_and_reports_every_case(reproduced: Project):
    # experiment=study's keys (cases: [], both observation modes) at the smoke budgets, on two cases
    overrides = ("experiment=smoke", "cases=[]", "study.observations=[paper,sensor]", "study.cases=[SFE,SAA-EFE]")
    result = reproduced.dvc("exp", "run", *[arg for o in overrides for arg in ("-S", o)])
    assert {"study@paper", "study@sensor", "report"} <= result.ran, result
    assert not any(s.startswith(("train@", "evaluate@")) for s in result.ran), result
    root = reproduced.root
    text = (root / "reports" / "report.md").read_text()
    for case in ("SFE", "SAA-EFE"):
        for obs in ("paper", "sensor"):
            assert f"| {case} | TD7, {obs} observation |" in text
            assert (root / "metrics" / obs / f"{case}.json").is_file()
    shown = reproduced.dvc("metrics", "show")
    assert "metrics/sensor/SAA-EFE.json" in shown.output, shown
    print(f"\ndvc exp run (study, 2 cases × 2 modes): {result.seconds:.1f} s")


def test_a_wrist_only_patient_gets_its_controller(reproduced: Project):
    """experiment=wrist_patient's keys at the smoke budgets: adding the wrist-only virtual_03 runs its
    data stages, its tremor from the wrist path, and trains and evaluates case auto on its tremor
    with the fallback references (virtual_01), the generic-trained baseline beside."""
    if not reproduced.full_pipeline:
        pytest.skip("REPRO_TARGETS covers only the data stages")
    wrist = {k: v for k, v in compose(["experiment=wrist_patient"]).items() if k in ("sim", "train", "evaluate")}
    overrides = ("experiment=smoke", "data.subjects=[virtual_01,virtual_03]", "cases=[auto]",
                 f"sim.tremor.source={wrist['sim']['tremor']['source']}", f"sim.tremor.patient={wrist['sim']['tremor']['patient']}",
                 f"train.subjects={wrist['train']['subjects']}", "train.generic_baseline=true",
                 f"evaluate.controllers=[{','.join(wrist['evaluate']['controllers'])}]")  # fmt: skip
    result = reproduced.dvc("exp", "run", *[arg for o in overrides for arg in ("-S", o)])
    assert data_stages(result.ran) == stages_of("virtual_03"), result
    assert {"train@auto", "evaluate@auto", "report"} <= result.ran, result
    root = reproduced.root
    doc = json.loads((root / "processed" / "tremor" / "virtual_03.json").read_text())
    assert doc["schema"] == "tremor-wrist/1" and doc["tremor"]
    summary = json.loads((root / "evaluation" / "auto" / "summary.json").read_text())
    assert summary["axes"] == "EFE" and summary["tremor"] == {"source": "patient", "patient": "virtual_03"}
    assert {r.split("/")[0] for r in summary["recordings"]} == {SHIPPED}
    assert "td7_generic" in json.loads((root / "metrics" / "auto.json").read_text())
    text = (root / "reports" / "report.md").read_text()
    assert "### virtual_03: tremor at 5.00 Hz" in text and "#### virtual_03: the controller trained on its tremor" in text
    print(f"\ndvc exp run (wrist patient): {result.seconds:.1f} s")
