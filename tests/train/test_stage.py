"""``python -m pipeline.stages.train <case>``: per-seed outputs, resolved config, curves, and clear errors."""

import json
import logging
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from pipeline.errors import ConfigError
from pipeline.sim.references import load_references
from pipeline.sim.reward import RELATIVE_TERMS
from pipeline.stages.train import cli
from pipeline.train.config import case_axes, training_params
from pipeline.train.export import load_meta
from pipeline.train.run import Member, train, train_members
from tests.train.conftest import tiny_params, write_params


def _run(params_path: Path, out: Path, case: str = "EFE") -> int:
    """The stage's command line, in-process (the resume test runs it as a real subprocess)."""
    return cli([case, "--params", str(params_path), "--no-progress", "--models", str(out / "models"),
                "--checkpoints", str(out / "checkpoints"), "--live", str(out / "live")])


@pytest.mark.training
@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")  # what the device loads
def test_stage_writes_a_model_dir_config_and_curves_per_seed(tmp_path, caplog):
    caplog.set_level(logging.INFO)
    params = tiny_params(tmp_path)  # seeds [0, 1]
    assert _run(write_params(tmp_path, params), tmp_path) == 0
    assert sorted(p.name for p in (tmp_path / "models" / "EFE").iterdir()) == ["seed_0", "seed_1"]
    actors = []
    for seed in (0, 1):
        model = tmp_path / "models" / "EFE" / f"seed_{seed}"
        assert sorted(p.name for p in model.iterdir()) == ["actor.pt", "config.yaml", "controller.pt", "encoder.pt"]
        cfg = yaml.safe_load((model / "config.yaml").read_text())
        assert cfg["case"] == "EFE" and cfg["seed"] == seed and cfg["batch_seeds"] == [0, 1]
        assert cfg["train"]["steps"] == 480 and cfg["agent"]["zs_dim"] == 16
        assert cfg["env_steps"] == 480 and cfg["references"] == ["S01/elbow_flexion_1", "S01/shoulder_flexion_1"]
        meta = load_meta(model / "controller.pt")
        assert meta["obs_dim"] == cfg["obs_dim"] and len(meta["f_max_N"]) == 7
        forces = torch.jit.load(str(model / "controller.pt"))(torch.zeros(3, cfg["obs_dim"]))
        assert forces.shape == (3, 7) and bool(((forces >= 0) & (forces <= torch.tensor(meta["f_max_N"]))).all())
        actor = torch.load(model / "actor.pt")
        assert all(isinstance(v, torch.Tensor) for v in actor.values())
        actors.append(actor)
        curves = tmp_path / "live" / "EFE" / f"seed_{seed}" / "plots" / "metrics" / "train"
        for name in ("return.tsv", "suppression/EFE.tsv", "reward/suppression.tsv", "steps_per_s.tsv"):
            assert (curves / name).exists(), name
    assert any(not torch.equal(actors[0][k], actors[1][k]) for k in actors[0]), "two seeds, the same weights"
    # the curves' directory holds curves only (DVC plots); the compact summary sits beside it (DVC metrics)
    assert sorted(p.name for p in (tmp_path / "live" / "EFE").iterdir()) == ["seed_0", "seed_1"]
    summary = json.loads((tmp_path / "live" / "EFE.json").read_text())
    assert summary["step"] == 480 and summary["n_seeds"] == 2
    assert {"return", "suppression", "voluntary_rms_deg", "updates"} <= summary["train"].keys()
    # the training state only serves to resume an interrupted run: gone once the model is written
    assert not (tmp_path / "checkpoints" / "EFE").exists()
    assert "training 480 environment steps per member (2 members" in caplog.text


@pytest.mark.training
def test_fewer_seeds_replace_the_case_directory(tmp_path):
    params = tiny_params(tmp_path, steps=160)
    assert _run(write_params(tmp_path, params), tmp_path) == 0
    params["train"]["seeds"] = [1]
    assert _run(write_params(tmp_path, params), tmp_path) == 0
    assert [p.name for p in (tmp_path / "models" / "EFE").iterdir()] == ["seed_1"]
    assert [p.name for p in (tmp_path / "live" / "EFE").iterdir()] == ["seed_1"]


def test_unknown_case_fails_cleanly_without_outputs(tmp_path, capsys):
    assert _run(write_params(tmp_path, tiny_params(tmp_path)), tmp_path, case="ELBOW") == 2
    assert "case 'ELBOW'" in capsys.readouterr().err
    assert not (tmp_path / "models").exists()


def test_missing_reference_file_names_it(tmp_path, capsys):
    params = tiny_params(tmp_path, subjects=["S01", "S99"])
    assert _run(write_params(tmp_path, params), tmp_path) == 2
    err = capsys.readouterr().err
    assert "S99.parquet" in err and "not found" in err
    assert not (tmp_path / "models").exists()


def test_unknown_train_key_is_rejected(tmp_path, capsys):
    params = tiny_params(tmp_path)
    params["train"]["stepz"] = 3
    assert _run(write_params(tmp_path, params), tmp_path) == 2
    assert "stepz" in capsys.readouterr().err


@pytest.mark.training
def test_checkpoint_of_other_configuration_is_refused(tmp_path):
    params = tiny_params(tmp_path)
    refs = load_references(tmp_path / "refs")
    train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False, stop_after=160)
    params["agent"]["actor_hidden"] = 24
    with pytest.raises(ConfigError, match="actor_hidden: 16 -> 24"):
        train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False)


@pytest.mark.training
def test_training_logs_suppression_of_finished_episodes(tmp_path):
    params = tiny_params(tmp_path)
    out = train("EFE", training_params(params), load_references(tmp_path / "refs"), progress=False)
    rows = [r for h in out.histories for r in h if "train/suppression/EFE" in r]
    assert rows and all(np.isfinite(r["train/suppression/EFE"]) for r in rows)
    assert {f"train/reward/{t}" for t in RELATIVE_TERMS} <= rows[-1].keys()


@pytest.mark.training
def test_checkpoint_of_other_seeds_is_refused_naming_both_lists(tmp_path):
    params = tiny_params(tmp_path)
    refs = load_references(tmp_path / "refs")
    train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False, stop_after=160)
    params["train"]["seeds"] = [0]
    with pytest.raises(ConfigError, match=r"checkpoint trains seeds \[0, 1\] of case EFE, this run seeds \[0\] of case EFE"):
        train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False)


def test_duplicate_seeds_are_rejected(tmp_path, capsys):
    params = tiny_params(tmp_path, seeds=[0, 0])
    assert _run(write_params(tmp_path, params), tmp_path) == 2
    assert "train.seeds must be a non-empty list of distinct integers" in capsys.readouterr().err


@pytest.mark.training
def test_members_of_different_cases_train_together_each_on_its_axes(tmp_path):
    params = tiny_params(tmp_path)
    members = [Member("EFE", 0), Member("SFE", 0)]
    out = train_members(members, training_params(params), load_references(tmp_path / "refs"), progress=False)
    assert [m.name for m in out.setup.members] == ["EFE/seed_0", "SFE/seed_0"]
    efe, sfe = ({k for r in h for k in r if k.startswith("train/suppression/")} for h in out.histories)
    assert efe == {"train/suppression/EFE"} and sfe == {"train/suppression/SFE"}
    assert all(n > 0 for n in out.training_steps)


PATIENT = {"subject": "p1", "axes": ["SFE", "EFE"], "dominant_hz": 5.4,
           "joints": {"SFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.3, "torque_peak_nm": 6.0},
                      "EFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.5, "torque_peak_nm": 2.0}}}


def _patient_params(tmp_path: Path, **train) -> dict:
    """Tiny params on the patient p1's tremor (processed/tremor/p1.json in tmp_path)."""
    tremor_dir = tmp_path / "tremor"
    tremor_dir.mkdir(exist_ok=True)
    (tremor_dir / "p1.json").write_text(json.dumps(PATIENT))
    params = tiny_params(tmp_path, **train)
    params["sim"]["tremor"].update({"source": "patient", "patient": "p1", "patient_dir": str(tremor_dir)})
    return params


@pytest.mark.training
@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_generic_baseline_trains_beside_the_patient_seeds_in_one_batch(tmp_path):
    params = _patient_params(tmp_path, generic_baseline=True)
    assert _run(write_params(tmp_path, params), tmp_path, case="auto") == 0
    case_dir = tmp_path / "models" / "auto"
    assert sorted(p.name for p in case_dir.iterdir()) == ["generic", "seed_0", "seed_1"]
    assert sorted(p.name for p in (case_dir / "generic").iterdir()) == ["seed_0", "seed_1"]
    for sub, source in (("", "patient"), ("generic", "generic")):
        cfg = yaml.safe_load((case_dir / sub / "seed_1" / "config.yaml").read_text())
        assert cfg["case"] == "auto" and cfg["axes"] == "SFE-EFE" and cfg["tremor_source"] == source
        assert cfg["sim"]["tremor"]["source"] == source and cfg["batch_seeds"] == [0, 1]
        meta = load_meta(case_dir / sub / "seed_1" / "controller.pt")
        assert meta["axes"] == "SFE-EFE" and meta["tremor_source"] == source
        assert (tmp_path / "live" / "auto" / sub / "seed_1" / "plots" / "metrics" / "train" / "return.tsv").exists()
    summary = json.loads((tmp_path / "live" / "auto.json").read_text())
    assert summary["n_seeds"] == 2 and summary["generic"]["n_seeds"] == 2


@pytest.mark.training
def test_generic_members_train_on_the_generic_ranges(tmp_path):
    params = _patient_params(tmp_path)
    out = train_members([Member("auto", 0), Member("auto", 0, "generic")], training_params(params), load_references(tmp_path / "refs"),
                        progress=False, stop_after=4)
    assert [m.name for m in out.setup.members] == ["auto/seed_0", "auto/generic/seed_0"]
    patient, generic = (out.setup.env(k).unwrapped for k in (0, 1))
    assert patient.case == generic.case == "SFE-EFE"
    assert patient.ranges.f1 == pytest.approx([5.15, 5.65])  # around the patient's 5.4 Hz
    assert generic.ranges.f1 == params["sim"]["randomisation"]["train"]["f1"]


def test_case_axes():
    assert case_axes("SAA-EFE").tolist() == [1, 3]
    with pytest.raises(ConfigError):
        case_axes("EFE-EFE")


@pytest.mark.training
def test_a_larger_budget_continues_from_the_finished_run(tmp_path):
    params = tiny_params(tmp_path)
    refs = load_references(tmp_path / "refs")
    first = train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False)
    params["train"]["steps"] = 960  # several more episodes: updates run in bursts at episode ends
    more = train("EFE", training_params(params), refs, checkpoint_dir=tmp_path / "ck", progress=False)
    assert first.env_steps == 480 and more.resumed_from == 480 and more.env_steps == 960
    assert all(b > a for a, b in zip(first.training_steps, more.training_steps))


@pytest.mark.training
@pytest.mark.parametrize("assignment", ["cyclic", "random"])
def test_cyclic_assignment_makes_one_batched_update_serve_every_seed(tmp_path, assignment):
    from pipeline.train.run import build

    from pipeline.sim.references import make_reference_parquet

    params = tiny_params(tmp_path, seeds=[0, 1, 2], assignment=assignment, steps=960)
    # every episode end is an assessment's end (TD7's early phase throughout): the late phase's
    # assessments of up to max_eps_late episodes end on each seed's own returns, apart by design
    params["agent"].update(use_checkpoints=True, steps_before_checkpointing=10**6)
    # eight recordings, of 53 and 61 steps: seeds that draw their own recordings end episodes apart
    refs = load_references([make_reference_parquet(tmp_path, "S02", takes=2, n_steps=(53, 61))])
    setup = build([Member("EFE", s) for s in (0, 1, 2)], training_params(params), refs)
    agent, calls = setup.agent, []
    step = agent.train_step
    agent.train_step = lambda active=None: (calls.append(None), step(active))[1]
    setup.trainer.run(params["train"]["steps"] // params["train"]["num_envs"])
    assert agent.training_steps.min() > 0
    if assignment == "cyclic":  # the seeds' episodes end together: every batched update is everyone's
        assert len(calls) == agent.training_steps.max() == agent.training_steps.min()
    else:  # each seed draws its own recordings: its bursts come at its own steps
        assert len(calls) > agent.training_steps.max()
