"""``python -m pipeline.stages.train <case>``: outputs, resolved config, curves, and clear errors."""

import logging
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from pipeline.errors import ConfigError
from pipeline.sim.references import load_references
from pipeline.stages.train import cli
from pipeline.train.export import load_meta
from pipeline.train.run import case_axes, train
from tests.train.conftest import tiny_params, write_params


def _run(params_path: Path, out: Path, case: str = "EFE") -> int:
    """The stage's command line, in-process (the resume test runs it as a real subprocess)."""
    return cli([case, "--params", str(params_path), "--no-progress", "--models", str(out / "models"),
                "--checkpoints", str(out / "checkpoints"), "--live", str(out / "live")])


def test_stage_writes_model_dir_config_and_curves(tmp_path, caplog):
    caplog.set_level(logging.INFO)
    params = tiny_params(tmp_path)
    assert _run(write_params(tmp_path, params), tmp_path) == 0
    model = tmp_path / "models" / "EFE"
    assert sorted(p.name for p in model.iterdir()) == ["actor.pt", "config.yaml", "controller.pt", "encoder.pt"]
    cfg = yaml.safe_load((model / "config.yaml").read_text())
    assert cfg["case"] == "EFE" and cfg["train"]["steps"] == 480 and cfg["agent"]["zs_dim"] == 16
    assert cfg["env_steps"] == 480 and cfg["references"] == ["S01/elbow_flexion_1", "S01/shoulder_flexion_1"]
    meta = load_meta(model / "controller.pt")
    assert meta["obs_dim"] == cfg["obs_dim"] and len(meta["f_max_N"]) == 7
    actor = torch.load(model / "actor.pt")
    assert all(isinstance(v, torch.Tensor) for v in actor.values())
    curves = tmp_path / "live" / "EFE" / "plots" / "metrics" / "train"
    for name in ("return.tsv", "suppression/EFE.tsv", "reward/torque.tsv", "steps_per_s.tsv"):
        assert (curves / name).exists(), name
    # the training state only serves to resume an interrupted run: gone once the model is written
    assert not (tmp_path / "checkpoints" / "EFE").exists()
    assert "training 480 environment steps" in caplog.text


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


def test_checkpoint_of_other_configuration_is_refused(tmp_path):
    params = tiny_params(tmp_path)
    refs = load_references(tmp_path / "refs")
    train("EFE", params, refs, checkpoint_dir=tmp_path / "ck", progress=False, stop_after=160)
    params["agent"]["actor_hidden"] = 24
    with pytest.raises(ConfigError, match="actor_hidden: 16 -> 24"):
        train("EFE", params, refs, checkpoint_dir=tmp_path / "ck", progress=False)


def test_training_logs_suppression_of_finished_episodes(tmp_path):
    params = tiny_params(tmp_path)
    out = train("EFE", params, load_references(tmp_path / "refs"), progress=False)
    rows = [r for r in out.history if "train/suppression/EFE" in r]
    assert rows and all(np.isfinite(r["train/suppression/EFE"]) for r in rows)
    assert {"train/reward/axis", "train/reward/torque", "train/reward/force", "train/reward/smooth",
            "train/reward/unwanted"} <= rows[-1].keys()


def test_case_axes():
    assert case_axes("SAA-EFE").tolist() == [1, 3]
    with pytest.raises(ConfigError):
        case_axes("EFE-EFE")


def test_a_larger_budget_continues_from_the_finished_run(tmp_path):
    params = tiny_params(tmp_path)
    refs = load_references(tmp_path / "refs")
    first = train("EFE", params, refs, checkpoint_dir=tmp_path / "ck", progress=False)
    params["train"]["steps"] = 960  # several more episodes: updates run in bursts at episode ends
    more = train("EFE", params, refs, checkpoint_dir=tmp_path / "ck", progress=False)
    assert first.env_steps == 480 and more.resumed_from == 480 and more.env_steps == 960
    assert more.training_steps > first.training_steps
