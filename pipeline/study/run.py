"""Run the study for one observation mode: train every case × seed, then evaluate every case.

``run_study(p, observation, root)`` deals ``study.cases`` out to ``study.workers`` processes
(spawned, one torch thread each). A worker trains all its cases × ``train.seeds`` as one batched
agent (``pipeline.train.run.train_members``: one gradient computation for every member, where one
process per case would pay the per-operation overhead once per case), writes their models, then
evaluates its cases with every controller on the paired test episodes. Everything goes below the
project's output directories, in the sub-directory ``study/<observation>``:

- ``models/study/<obs>/<case>/seed_<s>/``  the trained controllers (as ``models/<case>/``)
- ``dvclive/study/<obs>/<case>/seed_<s>/`` each member's training curves, ``<case>.json`` the last figures
- ``evaluation/study/<obs>/<case>/``       summary.json, episodes.csv (as ``evaluation/<case>/``)
- ``evaluation/study/<obs>/study.json``    the cases, the workers and where the time went
- ``metrics/<obs>/<case>.json``            the headline figures (DVC metrics; short paths: a terminal row)
- ``plots/study/<obs>/<case>/``            one episode's per-step series per controller

A worker resumes an interrupted training from ``checkpoints/study/<obs>/<group>/``.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from pipeline.errors import ConfigError
from pipeline.evaluate.run import evaluate_case, write_outputs
from pipeline.io import write_json
from pipeline.sim.references import load_references
from pipeline.study.config import BEYOND_CONTROLLERS, BEYOND_DIR, STUDY_FILE, StudyParams, group_name
from pipeline.train.case import case_summary, write_models
from pipeline.train.config import reference_files
from pipeline.train.run import Member, train_members

log = logging.getLogger(__name__)


def variant_params(p: StudyParams, observation: str) -> StudyParams:
    """``p`` with the observation mode set to ``observation`` (and nothing else changed)."""
    env = p.sim.env
    try:
        env = dataclasses.replace(env, observation=dataclasses.replace(env.observation, mode=observation))
    except ValueError as exc:
        raise ConfigError(p.source, f"sim.env with observation mode {observation}: {exc}") from None
    return dataclasses.replace(p, sim=dataclasses.replace(p.sim, env=env))


def deal(cases: list[str], workers: int) -> list[list[str]]:
    """``cases`` dealt out round-robin to at most ``workers`` non-empty groups (all cases cost alike:
    the observation and action sizes do not depend on the case)."""
    n = max(1, min(workers, len(cases)))
    return [cases[i::n] for i in range(n)]


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(processName)s %(name)s %(levelname)s %(message)s",
                        datefmt="%H:%M:%S")


def beyond_params(p: StudyParams) -> StudyParams:
    """``p`` for the evaluation beyond the test ranges: ``sim.randomisation.beyond``, and only the
    controllers of ``BEYOND_CONTROLLERS`` that ``evaluate.controllers`` lists, without figures."""
    controllers = [c for c in p.evaluate.controllers if c in BEYOND_CONTROLLERS]
    return dataclasses.replace(p, evaluate=dataclasses.replace(p.evaluate, ranges="beyond", gif_frames=0,
                                                               controllers=controllers))


def train_and_evaluate(p: StudyParams, cases: list[str], root: Path, group: str, metrics_group: str,
                       checkpoint_dir: Path, beyond: bool = False) -> dict[str, Any]:
    """Train ``cases`` × ``train.seeds`` as one batch, write their models and curves below ``group``
    of each output directory (the metrics below ``metrics_group``), evaluate each case; returns this
    worker's timings (s) and counts."""
    seeds = p.train.seeds
    references = load_references(reference_files(p, root))
    members = [Member(case, s) for case in cases for s in seeds]
    live = root / "dvclive" / group
    t0 = time.perf_counter()
    outcome = train_members(members, p, references, checkpoint_dir, [live / m.name for m in members], progress=False)
    for case in cases:
        histories = [h for m, h in zip(members, outcome.histories) if m.case == case]
        write_json(case_summary(seeds, histories), live / f"{case}.json")
    write_models(outcome, root / "models" / group)
    shutil.rmtree(checkpoint_dir, ignore_errors=True)
    t1 = time.perf_counter()
    # (params, output group, DVC metrics and plots): the test ranges; beyond them, the same models on
    # wider ranges, the evaluation directory only
    evaluations = [(p, group, True)] + ([(beyond_params(p), f"{group}/{BEYOND_DIR}", False)] if beyond else [])
    for case in cases:
        for case_params, out_group, dvc_views in evaluations:
            ev = evaluate_case(case, case_params, root=root, models_dir=root / "models" / group, references=references)
            # one batch trains all of a worker's cases: its speed is in study.json, not per case
            ev.training_steps_per_s = None
            write_outputs(ev, root, out_group, metrics_group, dvc_views=dvc_views)
            log.info("%s %s: td7 %s", out_group, case, ev.compact_metrics().get("td7"))
    t2 = time.perf_counter()
    return {"cases": cases, "members": len(members), "train_s": round(t1 - t0, 1), "evaluate_s": round(t2 - t1, 1),
            "env_steps_per_member": outcome.env_steps, "updates_per_member": max(outcome.training_steps),
            "train_cpu_s": round(outcome.cpu_s, 1)}


def run_study(p: StudyParams, observation: str, root: Path = Path("."),
              checkpoints: Path = Path("checkpoints")) -> dict[str, Any]:
    """Train and evaluate every case of ``study.cases`` with ``observation`` (module docstring);
    returns and writes ``evaluation/study/<observation>/study.json``."""
    cfg = p.study
    if observation not in cfg.observations:
        raise ConfigError(p.source, f"observation mode {observation!r} is not in study.observations {cfg.observations}")
    p = variant_params(p, observation)
    if not cfg.animate:
        p = dataclasses.replace(p, evaluate=dataclasses.replace(p.evaluate, gif_frames=0))
    group = group_name(observation)
    groups = deal(list(cfg.cases), cfg.workers)
    log.info("%s: %d cases × %d seeds in %d worker process(es): %s", group, len(cfg.cases),
             len(p.train.seeds), len(groups), ["+".join(g) for g in groups])
    t0 = time.perf_counter()
    jobs = [(p, g, root, group, observation, checkpoints / group / f"group_{i}_of_{len(groups)}", cfg.beyond)
            for i, g in enumerate(groups)]
    if len(groups) == 1:
        results = [train_and_evaluate(*jobs[0])]
    else:
        with ProcessPoolExecutor(len(groups), mp_context=get_context("spawn"), initializer=_worker_init) as pool:
            results = list(pool.map(train_and_evaluate, *zip(*jobs)))
    wall = time.perf_counter() - t0
    outputs = [root / sub / group for sub in ("models", "dvclive", "evaluation", "plots")] + [root / "metrics" / observation]
    for base in outputs:  # cases no longer in the study
        for stale in base.glob("*") if base.is_dir() else []:
            name = stale.name.removesuffix(".json")
            if name not in cfg.cases and stale.name not in (STUDY_FILE, BEYOND_DIR):
                shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    summary = {"observation": observation, "cases": list(cfg.cases), "seeds": list(p.train.seeds),
               "workers": results, "wall_s": round(wall, 1)}
    write_json(summary, root / "evaluation" / group / STUDY_FILE)
    return summary
