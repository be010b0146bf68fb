"""Typed configuration of the study (``study:`` in params.yaml, ``conf/study/default.yaml``) and
where its outputs go (``group_name``, ``STUDY_FILE``). ``study_params(params)`` types, once, every
section the study reads (``StudyParams``: the evaluation's, ``pipeline.evaluate.config``, and ``study``)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.evaluate.config import EvaluationParams, evaluation_params
from pipeline.sim.observation import MODES
from pipeline.train.config import case_axes

#: The joints that carry tremor in the paper's study (docs/model.md §4).
TREMOR_AXES = ("SFE", "SAA", "SEIR", "EFE")


def all_cases() -> list[str]:
    """The paper's 15 tremor cases: every non-empty combination of TREMOR_AXES, single axes first."""
    return ["-".join(c) for r in range(1, len(TREMOR_AXES) + 1) for c in itertools.combinations(TREMOR_AXES, r)]


@dataclass
class StudyConfig:
    """Which tremor cases and observation modes the study trains and evaluates, and how.

    Every case trains ``train.seeds`` with the rest of params.yaml as it is; one stage instance per
    observation mode (``study@<mode>``) trains all its cases × seeds in ``workers`` processes, each
    process one batched agent over its share of the cases.
    """

    observations: list[str]
    """Observation modes (``sim.env.observation.mode``): one ``study@<mode>`` each; empty: no study."""
    cases: list[str]
    """Tremor cases, axes joined by '-' (conf/: the paper's 15, ``all_cases()``)."""
    workers: int
    """Processes per observation mode (one torch thread each); the cases are dealt out between them."""
    animate: bool
    """Render ``arm.gif`` for every case (≈ 5 s of CPU per case)."""
    beyond: bool
    """Also evaluate every case on ``sim.randomisation.beyond``, ranges wider than the test ranges,
    with TD7 and the baselines that need no privileged signal beside it (``BEYOND_CONTROLLERS``)."""


#: The controllers evaluated beyond the test ranges (those of ``evaluate.controllers`` among them).
BEYOND_CONTROLLERS = ("td7", "none", "classical", "predictive")
#: The sub-directory of a mode's study evaluations that holds the beyond-test-ranges evaluation.
BEYOND_DIR = "beyond"


def study_config(params: dict[str, Any], source: str | Path = "params.yaml") -> StudyConfig:
    """The typed ``study`` section, with its values checked."""
    cfg = typed(StudyConfig, section(params, "study", source), source, "study")
    unknown = [m for m in cfg.observations if m not in MODES]
    if unknown or len(set(cfg.observations)) != len(cfg.observations):
        raise ConfigError(source, f"study.observations must be distinct modes of {list(MODES)}, got {cfg.observations}")
    if not cfg.cases or len(set(cfg.cases)) != len(cfg.cases):
        raise ConfigError(source, f"study.cases must be a non-empty list of distinct cases, got {cfg.cases}")
    for case in cfg.cases:
        case_axes(case)
    if cfg.workers < 1:
        raise ConfigError(source, f"study.workers must be >= 1, got {cfg.workers}")
    return cfg


@dataclass
class StudyParams(EvaluationParams):
    """The evaluation's sections and ``study``, typed and checked (``study_params``)."""

    study: StudyConfig


def study_params(params: dict[str, Any], source: str | Path = "params.yaml") -> StudyParams:
    """``StudyParams`` from the whole params.yaml ``params``; ConfigError naming ``source``."""
    return StudyParams(**vars(evaluation_params(params, source)), study=study_config(params, source))


def group_name(observation: str) -> str:
    """The sub-directory of the study's outputs for ``observation``: ``study/<observation>``."""
    return f"study/{observation}"


#: Per observation mode: what the study ran and where its time went (``evaluation/study/<obs>/``).
STUDY_FILE = "study.json"
