"""Read a study's evaluations back, per observation mode: from the DVC study or from a sweep.

A *variant* is one observation mode's evaluations: per case the ``summary.json`` and
``episodes.csv`` that ``pipeline.evaluate.run.write_outputs`` wrote. ``study_variants`` reads the
DVC study's ``evaluation/study/<obs>/``; ``sweep_variants`` reads the job directories of a Hydra
sweep (``pipeline.sweep``: one job per case and observation mode, on a cluster), taking each job's
observation mode from the ``params.yaml`` it ran.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from pipeline.errors import DataError
from pipeline.evaluate.run import SUMMARY_FILE, read_evaluation
from pipeline.study.config import BEYOND_DIR, STUDY_FILE, group_name


@dataclass
class Variant:
    """One observation mode's evaluations; ``metrics[case]`` is the case's summary.json."""

    observation: str
    metrics: dict[str, dict[str, Any]] = field(default_factory=dict)
    episodes: list[pd.DataFrame] = field(default_factory=list)
    timing: dict[str, Any] | None = None  # evaluation/study/<obs>/study.json, if there
    beyond: Variant | None = None  # the same models evaluated beyond the test ranges, if they were

    @property
    def table(self) -> pd.DataFrame:
        """Every case's episodes, one row per controller × seed × episode × recording."""
        return pd.concat(self.episodes, ignore_index=True) if self.episodes else pd.DataFrame()

    def add(self, case_dir: Path) -> None:
        """Add the case evaluated in ``case_dir`` (``summary.json`` and ``episodes.csv``)."""
        summary, episodes = read_evaluation(case_dir)
        case = summary.get("case", case_dir.name)
        if case in self.metrics:
            raise DataError(case_dir / SUMMARY_FILE, f"case {case!r} of observation mode {self.observation!r} evaluated twice")
        self.metrics[case] = summary
        self.episodes.append(episodes)


def study_variants(root: Path, observations: Sequence[str], cases: Sequence[str]) -> dict[str, Variant]:
    """The DVC study's variants: ``<root>/evaluation/study/<obs>/<case>/`` for every mode and case."""
    out = {}
    for obs in observations:
        base = root / "evaluation" / group_name(obs)
        variant = Variant(obs)
        for case in cases:
            variant.add(base / case)
        timing = base / STUDY_FILE
        variant.timing = json.loads(timing.read_text()) if timing.is_file() else None
        beyond = [base / BEYOND_DIR / case for case in cases if (base / BEYOND_DIR / case).is_dir()]
        if beyond:
            variant.beyond = Variant(obs)
            for case_dir in beyond:
                variant.beyond.add(case_dir)
        out[obs] = variant
    return out


def _job_observation(job: Path) -> str:
    params_file = job / "params.yaml"
    try:
        params = yaml.safe_load(params_file.read_text())
        return str(params["sim"]["env"]["observation"]["mode"])
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise DataError(params_file, f"cannot read the job's observation mode ({exc})") from None


def sweep_variants(sweep_dir: Path) -> dict[str, Variant]:
    """The variants of a sweep: every job directory below ``sweep_dir`` holding ``params.yaml`` and
    ``evaluation/<case>/summary.json``, grouped by the job's observation mode."""
    jobs = sorted(p.parent for p in Path(sweep_dir).glob("*/params.yaml"))
    if not jobs:
        raise DataError(sweep_dir, "no sweep job directories (<job>/params.yaml) found")
    out: dict[str, Variant] = {}
    for job in jobs:
        obs = _job_observation(job)
        variant = out.setdefault(obs, Variant(obs))
        for case_dir in sorted(p.parent for p in (job / "evaluation").glob("*/summary.json")):
            variant.add(case_dir)
    if not any(v.metrics for v in out.values()):
        raise DataError(sweep_dir, "the sweep's jobs hold no evaluated case (evaluation/<case>/summary.json)")
    return out
