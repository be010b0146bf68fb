"""Train one tremor case's seeds and write what the training stage leaves behind.

``train_case(case, p, models_dir, checkpoints_dir, live_dir)`` trains every seed of
``train.seeds`` together (``pipeline.train.run.train_members``), resuming from and checkpointing to
``<checkpoints_dir>/<case>/``; it writes each seed's curves below ``<live_dir>/<case>/``, the compact
summary ``<live_dir>/<case>.json`` (``case_summary``: the last logged figures, median over the
seeds) and the models ``<models_dir>/<case>/seed_<s>/`` (``write_models``: actor.pt, encoder.pt,
controller.pt, config.yaml; the whole case directory atomically). With ``train.generic_baseline``
the generic-trained members go to ``generic/seed_<s>/`` and the ``generic`` block of the summary.
The study (``pipeline.study.run``) and the sweeps (``pipeline.sweep``) write their cases the same way.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.io import atomic_dir, write_json
from pipeline.train.export import write_model_dir
from pipeline.sim.env_config import sim_section
from pipeline.train.config import TrainingParams
from pipeline.train.run import GENERIC, Outcome, case_members, member_sim, train_members

#: The summary's figures: the last logged value of each, median over the seeds.
SUMMARY_KEYS = ("train/return", "train/suppression/", "train/voluntary_rms_deg/", "train/force_n", "train/updates",
                "train/steps_per_s")


def last_values(history: Sequence[dict[str, float]]) -> dict[str, float]:
    """The latest logged value of every metric of one member's history (as dvclive's summary)."""
    out: dict[str, float] = {}
    for row in history:
        out.update(row)
    return out


def case_summary(seeds: Sequence[int], histories: Sequence[Sequence[dict[str, float]]]) -> dict[str, Any]:
    """Compact figures of one case's seeds: ``step`` and the SUMMARY_KEYS' medians over seeds, nested."""
    last = [last_values(h) for h in histories]
    out: dict[str, Any] = {"step": int(max((v.get("step", 0) for v in last), default=0)), "n_seeds": len(seeds)}
    keys = sorted({k for v in last for k in v if k.startswith(SUMMARY_KEYS)})
    for key in keys:
        values = [v[key] for v in last if key in v and np.isfinite(v[key])]
        if not values:
            continue
        node = out
        *parents, leaf = key.split("/")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = float(np.median(values))
    return out


def write_models(outcome: Outcome, models_dir: str | Path) -> list[Path]:
    """``<models_dir>/<case>/<member directory>/`` (``seed_<s>/``; the generic-trained baseline's
    ``generic/seed_<s>/``) for every member of ``outcome``; each case's directory atomically."""
    s = outcome.setup
    written = []
    for case in dict.fromkeys(m.case for m in s.members):
        with atomic_dir(Path(models_dir) / case) as tmp:
            for k, m in enumerate(s.members):
                if m.case != case:
                    continue
                sim = member_sim(s.sim, m)
                resolved = {
                    "case": case,
                    "axes": s.env(k).unwrapped.case,  # the tremor axes trained on (case auto: the patient's)
                    "seed": m.seed,
                    "tremor_source": m.tremor_source or sim.physics.tremor.source,
                    "batch_seeds": [b.seed for b in s.members if b.case == case and b.tremor_source == m.tremor_source],
                    "train": dataclasses.asdict(s.cfg),
                    "agent": dataclasses.asdict(s.agent_cfg),
                    "sim": sim_section(sim),
                    "references": [r.name for r in s.references],
                    "obs_dim": s.spec["obs_dim"],
                    "action_dim": s.spec["action_dim"],
                    "env_steps": outcome.env_steps,
                    "training_steps": outcome.training_steps[k],
                    "device": str(s.device),
                }
                write_model_dir(tmp / m.directory, s.agent.export_modules(k, use_checkpoint=True), s.env(k), resolved)
        written.append(Path(models_dir) / case)
    return written


def train_case(case: str, p: TrainingParams, models_dir: Path, checkpoints_dir: Path, live_dir: Path,
               progress: bool = True) -> Path:
    """Train ``train.seeds`` of ``case`` (resuming from ``checkpoints_dir/<case>``), write
    ``models_dir/<case>/seed_<s>/`` and ``live_dir/<case>.json``; return ``models_dir/<case>``.

    The training-state checkpoint exists only to resume an interrupted run: once the model directory
    is written it is deleted, so a later run with other settings starts afresh instead of meeting a
    checkpoint of a different configuration.
    """
    members = case_members(case, p.train.seeds, p.train.generic_baseline)
    checkpoint_dir = Path(checkpoints_dir) / case
    case_live = Path(live_dir) / case
    keep = {m.directory.split("/")[0] for m in members}
    if case_live.is_dir():  # curves of seeds no longer trained would pass for this run's
        for stale in case_live.iterdir():
            if stale.name not in keep:
                shutil.rmtree(stale) if stale.is_dir() else stale.unlink()
    outcome = train_members(members, p, checkpoint_dir=checkpoint_dir,
                            live_dirs=[case_live / m.directory for m in members], progress=progress)
    primary = [k for k, m in enumerate(members) if not m.tremor_source]
    summary = case_summary([members[k].seed for k in primary], [outcome.histories[k] for k in primary])
    baseline = [k for k, m in enumerate(members) if m.tremor_source == GENERIC]
    if baseline:  # the generic-trained controllers' figures beside the patient-trained ones'
        summary[GENERIC] = case_summary([members[k].seed for k in baseline], [outcome.histories[k] for k in baseline])
    write_json(summary, Path(live_dir) / f"{case}.json")
    (path,) = write_models(outcome, models_dir)
    shutil.rmtree(checkpoint_dir, ignore_errors=True)
    return path
