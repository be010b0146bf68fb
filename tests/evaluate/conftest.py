"""A tiny project for evaluation tests: fixture references, params, a dummy trained controller."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from .evalproject import MOVEMENTS, N_STEPS, SEEDS, SUBJECT, TRAINING_STEPS_PER_S, small_params, write_params

from tests.shipped import shipped_config
from pipeline.config import compose

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def project(tmp_path_factory) -> Path:
    """``root/processed/reference/virtual_01.parquet`` and ``root/models/EFE/seed_<s>/`` for the
    fixture's seeds (random weights)."""
    from pipeline.evaluate import rollout
    from pipeline.evaluate.config import EvaluateConfig
    from .dummy import write_dummy_models
    from pipeline.sim.references import load_references, make_reference_parquet

    root = tmp_path_factory.mktemp("project")
    path = make_reference_parquet(root / "processed" / "reference", SUBJECT, MOVEMENTS, takes=1, n_steps=N_STEPS)
    env = rollout.make_env(load_references([path]), compose()["sim"], "EFE", shipped_config(EvaluateConfig))
    write_dummy_models(root / "models", "EFE", env.single_observation_space.shape[0], env.f_max, seeds=SEEDS)
    env.close()
    return root


@pytest.fixture(scope="session")
def sim():
    """The typed ``sim`` section of params composed from conf/ (parsed once: it takes ~1 s)."""
    from pipeline.sim.env_config import sim_parts

    return sim_parts(compose()["sim"])


@pytest.fixture(scope="session")
def references(project):
    from pipeline.sim.references import load_references

    return load_references(project / "processed" / "reference" / f"{SUBJECT}.parquet")


@pytest.fixture(scope="session")
def evaluated(project, tmp_path_factory) -> Path:
    """A copy of the project after ``evaluate EFE`` (2 episodes) and ``report``, with the training
    stage's ``dvclive/EFE.json`` (its steps/s) in place."""
    import json
    import shutil

    from pipeline.stages import evaluate as evaluate_stage
    from pipeline.stages import report as report_stage

    root = tmp_path_factory.mktemp("evaluated")
    shutil.copytree(project, root, dirs_exist_ok=True)
    (root / "dvclive").mkdir()
    (root / "dvclive" / "EFE.json").write_text(json.dumps({"train": {"steps_per_s": TRAINING_STEPS_PER_S}, "step": 480}))
    params = write_params(root, small_params(episodes_per_recording=2, gif_frames=0))
    assert evaluate_stage.cli(["EFE", "--params", str(params), "--root", str(root), "--no-progress"]) == 0
    assert report_stage.cli(["--params", str(params), "--root", str(root)]) == 0
    return root
