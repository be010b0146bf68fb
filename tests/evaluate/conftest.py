"""A tiny project for evaluation tests: fixture references, params, a dummy trained controller."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from .evalproject import MOVEMENTS, N_STEPS, SUBJECT

from pipeline.config import compose

torch.set_num_threads(1)


@pytest.fixture(scope="session")
def project(tmp_path_factory) -> Path:
    """``root/processed/reference/virtual_01.parquet`` and ``root/models/EFE`` (random weights)."""
    from pipeline.evaluate import rollout
    from pipeline.evaluate.config import EvaluateConfig
    from pipeline.evaluate.dummy import write_dummy_model
    from pipeline.sim.references import load_references, make_reference_parquet

    root = tmp_path_factory.mktemp("project")
    path = make_reference_parquet(root / "processed" / "reference", SUBJECT, MOVEMENTS, takes=1, n_steps=N_STEPS)
    env = rollout.make_env(load_references([path]), compose()["sim"], "EFE", EvaluateConfig())
    write_dummy_model(root / "models", "EFE", env.single_observation_space.shape[0], env.f_max)
    env.close()
    return root


@pytest.fixture(scope="session")
def sim():
    """The typed ``sim`` section of params composed from conf/ (parsed once: it takes ~1 s)."""
    from pipeline.sim.vector_env import sim_parts

    return sim_parts(compose()["sim"])


@pytest.fixture(scope="session")
def references(project):
    from pipeline.sim.references import load_references

    return load_references(project / "processed" / "reference" / f"{SUBJECT}.parquet")
