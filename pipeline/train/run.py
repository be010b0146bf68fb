"""Train one TD7 agent for one tremor case: environment, agent, loop, logging, checkpoints.

``train(case, params, paths)`` builds the vector environment from the reference trajectories and
``params`` (the whole params.yaml as a dict), the agent and the ``pipeline.agent.Trainer``, resumes
from ``checkpoints/<case>/state.pt`` when one is there, and runs the budget (``train.steps``
environment steps) in chunks: every ``train.log_every`` steps the finished episodes' figures go to
dvclive and the progress bar, every ``train.checkpoint_every`` steps the whole training state is
saved. Logged per window (means over the episodes that ended in it):

- ``train/return``: episode return; ``train/reward/<term>``: mean per step of each reward term
- ``train/suppression/<axis>``: tremor-band (3-13 Hz) power removed on each tremor axis, %
  (median over episodes) -- deviation with the exoskeleton against the same tremor without it
- ``train/voluntary_rms_deg/<axis>``: RMS of the slow (< 2 Hz) deviation, deg
- ``train/force_n``: mean summed cable force, N; ``train/steps_per_s``; losses of the last update
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pipeline.agent import TD7, TD7Config, Trained, Trainer
from pipeline.arm import JOINTS
from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.sim.references import Reference, load_references, movement_groups
from pipeline.sim.vector_env import make_vector_env
from pipeline.train import state as checkpoint
from pipeline.train.config import RESUMABLE_FIELDS, TrainConfig
from pipeline.train.episodes import EpisodeStats, EpisodeSummary

log = logging.getLogger(__name__)


def case_axes(case: str) -> np.ndarray:
    """Joint indices of a case string such as ``SAA-EFE``; ConfigError for an unknown axis."""
    names = case.split("-")
    unknown = [n for n in names if n not in JOINTS]
    if not case or unknown or len(set(names)) != len(names):
        raise ConfigError("params.yaml", f"case {case!r}: tremor axes must be distinct names of {list(JOINTS)} joined by '-'")
    return np.array([JOINTS.index(n) for n in names])


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name not in ("cpu", "cuda") and not name.startswith("cuda:"):
        raise ConfigError("params.yaml", f"train.device must be auto, cpu or cuda, got {name!r}")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError("params.yaml", f"train.device={name} but CUDA is not available on this machine")
    return torch.device(name)


def reference_files(cfg: TrainConfig, params: dict[str, Any], root: Path = Path(".")) -> list[Path]:
    """``<reference_dir>/<subject>.parquet`` for ``train.subjects`` (or ``data.subjects``)."""
    subjects = list(cfg.subjects) or list(section(params, "data.subjects"))
    if not subjects:
        raise ConfigError("params.yaml", "no subjects to train on (train.subjects and data.subjects are empty)")
    return [root / cfg.reference_dir / f"{s}.parquet" for s in subjects]


def _references_id(refs: list[Reference]) -> list[str]:
    return [f"{r.name}:{r.n_samples}:{hashlib.sha1(np.ascontiguousarray(r.q_ref).tobytes()).hexdigest()[:12]}" for r in refs]


def _movement_group(info: dict[str, Any]) -> Any:
    return info.get("group")  # one replay sub-buffer per movement (per_group_replay)


def _one_group(info: dict[str, Any]) -> None:
    return None  # a single replay buffer


@dataclass
class Setup:
    """Everything one training run is made of."""

    case: str
    cfg: TrainConfig
    agent_cfg: TD7Config
    references: list[Reference]
    trainer: Trainer
    device: torch.device
    spec: dict[str, Any]  # what the checkpoint fingerprint covers

    @property
    def agent(self) -> TD7:
        return self.trainer.agent

    @property
    def env(self):
        return self.trainer.env


def build(case: str, params: dict[str, Any], references: list[Reference], source: str | Path = "params.yaml") -> Setup:
    """Environment (wrapped in EpisodeStats), agent and trainer for ``case`` from ``params``."""
    cfg = typed(TrainConfig, section(params, "train", source), source, "train")
    agent_cfg = typed(TD7Config, section(params, "agent", source), source, "agent")
    seed = int(section(params, "seed", source))
    axes = case_axes(case)
    if cfg.steps < 1 or cfg.num_envs < 1 or cfg.checkpoint_every < 1 or cfg.log_every < 1 or cfg.threads < 1:
        raise ConfigError(source, "train.steps, num_envs, checkpoint_every, log_every and threads must be >= 1")
    torch.set_num_threads(cfg.threads)
    device = resolve_device(cfg.device)
    sim = params.get("sim", {})
    try:
        env = make_vector_env(references, sim, cfg.num_envs, ranges=cfg.ranges, seed=seed, case=case, assignment="random")
    except ValueError as exc:
        raise ConfigError(source, f"sim/train: {exc}") from None
    env = EpisodeStats(env, axes, rate_hz=1.0 / env.unwrapped.dt if hasattr(env, "unwrapped") else 40.0)
    obs_dim = int(env.single_observation_space.shape[0])
    action_dim = int(env.single_action_space.shape[0])
    n_groups = len(movement_groups(references))
    # the budget only enters the agent through the noise decay schedule
    agent = TD7(obs_dim, action_dim, agent_cfg, n_groups=n_groups, device=device, seed=seed,
                total_env_steps=cfg.steps if agent_cfg.noise_decay else None)
    trainer = Trainer(env, agent, seed=seed, group_fn=_movement_group if agent_cfg.per_group_replay else _one_group)
    spec = {
        "case": case, "seed": seed, "obs_dim": obs_dim, "action_dim": action_dim, "n_groups": n_groups,
        "agent": dataclasses.asdict(agent_cfg), "sim": sim,
        "train": {k: v for k, v in dataclasses.asdict(cfg).items() if k not in RESUMABLE_FIELDS},
        "references": _references_id(references),
    }
    # noise decay is scheduled over the budget: a checkpoint only fits a run with the same budget
    if agent_cfg.noise_decay:
        spec["train"]["steps"] = cfg.steps
    return Setup(case, cfg, agent_cfg, references, trainer, device, spec)


# --------------------------------------------------------------------------------------- logging
@dataclass
class Window:
    """Accumulates what one logging window reports."""

    episodes: list[EpisodeSummary] = field(default_factory=list)
    losses: dict[str, float] = field(default_factory=dict)

    def row(self) -> dict[str, float]:
        out: dict[str, float] = {}
        eps = self.episodes
        if eps:
            out["train/return"] = float(np.mean([e.episode_return for e in eps]))
            out["train/episode_length"] = float(np.mean([e.length for e in eps]))
            for term in eps[0].terms:
                out[f"train/reward/{term}"] = float(np.mean([e.terms[term] for e in eps]))
            for axis in eps[0].suppression:
                out[f"train/suppression/{axis}"] = 100.0 * float(np.nanmedian([e.suppression[axis] for e in eps]))
                out[f"train/voluntary_rms_deg/{axis}"] = float(np.nanmedian([e.voluntary_rms_deg[axis] for e in eps]))
            out["train/force_n"] = float(np.mean([e.mean_force_n for e in eps]))
            out["train/episodes"] = float(len(eps))
        out.update({f"train/{k}": v for k, v in self.losses.items()})
        return out


class Live:
    """dvclive logger whose history lives in the training state (replayed on resume)."""

    def __init__(self, directory: Path | None, history: list[dict[str, float]]):
        self.live = None
        if directory is not None:
            from dvclive import Live as DvcLive

            self.live = DvcLive(dir=str(directory), save_dvc_exp=False, dvcyaml=None, resume=False)
        self.history = list(history)
        for row in self.history:
            self._write(row)

    def _write(self, row: dict[str, float]) -> None:
        if self.live is None:
            return
        self.live.step = int(row["step"])
        for k, v in row.items():
            if k != "step" and math.isfinite(v):
                self.live.log_metric(k, v)

    def log(self, row: dict[str, float]) -> None:
        self.history.append(row)
        self._write(row)

    def close(self) -> None:
        if self.live is not None:
            self.live.make_summary()
            self.live.end()


# ------------------------------------------------------------------------------------------- run
@dataclass
class Outcome:
    """What a finished run hands to the stage."""

    setup: Setup
    env_steps: int
    training_steps: int
    resumed_from: int | None
    history: list[dict[str, float]]
    wall_s: float  # of this invocation
    cpu_s: float  # CPU time of this process during it (≈ wall time on an idle machine, one thread)


def _suppression_text(row: dict[str, float]) -> str:
    parts = [f"{k.rsplit('/', 1)[1]} {v:.0f}%" for k, v in row.items() if k.startswith("train/suppression/")]
    return ", ".join(parts) or "-"


def train(
    case: str,
    params: dict[str, Any],
    references: list[Reference] | None = None,
    checkpoint_dir: str | Path | None = None,
    live_dir: str | Path | None = None,
    source: str | Path = "params.yaml",
    progress: bool = True,
    stop_after: int | None = None,
) -> Outcome:
    """Train ``case`` to the budget, resuming from ``checkpoint_dir`` (None: no checkpoints).

    ``references`` default to the files named by ``reference_files``. ``stop_after`` (environment
    steps) ends the run early, as a kill would (used by tests and benchmarks).
    """
    from tqdm import tqdm

    if references is None:
        references = load_references(reference_files(typed(TrainConfig, section(params, "train", source), source, "train"), params))
    setup = build(case, params, references, source)
    cfg, trainer = setup.cfg, setup.trainer
    n_envs = cfg.num_envs
    total_vsteps = math.ceil(cfg.steps / n_envs)
    log_vsteps = max(1, math.ceil(cfg.log_every / n_envs))
    ckpt_vsteps = max(1, math.ceil(cfg.checkpoint_every / n_envs))

    history: list[dict[str, float]] = []
    resumed_from = None
    if checkpoint_dir is not None:
        saved = checkpoint.load(checkpoint_dir, setup.spec, map_location=setup.device)
        if saved is not None:
            try:
                trainer.load_state_dict(saved.trainer)
            except (ValueError, KeyError, RuntimeError) as exc:
                raise ConfigError(Path(checkpoint_dir) / checkpoint.STATE_FILE,
                                  f"checkpoint does not fit this run ({exc}); delete it to train afresh") from None
            checkpoint.restore_torch_rng(saved.torch_rng)
            history = saved.history
            resumed_from = saved.env_steps
            log.info("%s: resumed from %s at %d environment steps", case, checkpoint_dir, saved.env_steps)
    log.info("%s: training %d environment steps (%d envs × %d steps) on %s, %d torch thread(s); obs %d, "
             "%d actuators, %d reference recordings in %d movement groups",
             case, cfg.steps, n_envs, total_vsteps, setup.device, cfg.threads, setup.spec["obs_dim"],
             setup.spec["action_dim"], len(references), setup.spec["n_groups"])
    if trainer.vector_steps < total_vsteps and trainer.env_steps < setup.agent_cfg.start_steps:
        log.info("%s: %d random-action steps fill the replay before training starts", case, setup.agent_cfg.start_steps)

    live = Live(Path(live_dir) if live_dir is not None else None, history)
    window = Window()

    def on_event(event) -> None:
        if isinstance(event, Trained):
            window.losses = {k: float(v) for k, v in event.metrics.items()}

    t0, c0 = time.perf_counter(), time.process_time()
    start_steps = trainer.env_steps
    bar = tqdm(total=total_vsteps * n_envs, initial=trainer.env_steps, unit="step", unit_scale=True,
               desc=f"train {case}", disable=not progress, mininterval=2.0, dynamic_ncols=True)
    last_log_t, last_log_steps = t0, trainer.env_steps
    try:
        while trainer.vector_steps < total_vsteps:
            v = trainer.vector_steps
            target = min(total_vsteps, (v // log_vsteps + 1) * log_vsteps, (v // ckpt_vsteps + 1) * ckpt_vsteps)
            if stop_after is not None:
                target = min(target, max(v + 1, math.ceil(stop_after / n_envs)))
            trainer.run(target - v, on_event)
            bar.update(trainer.env_steps - bar.n)
            window.episodes.extend(trainer.env.drain())
            v = trainer.vector_steps
            if v % log_vsteps == 0 or v == total_vsteps:
                now = time.perf_counter()
                row = {"step": float(trainer.env_steps), **window.row(),
                       "train/steps_per_s": (trainer.env_steps - last_log_steps) / max(now - last_log_t, 1e-9),
                       "train/updates": float(setup.agent.training_steps)}
                last_log_t, last_log_steps = now, trainer.env_steps
                live.log(row)
                if "train/return" in row:
                    bar.set_postfix_str(f"return {row['train/return']:.1f}, suppression {_suppression_text(row)}")
                log.debug("%s: %s", case, row)
                window = Window()
            at_checkpoint = v % ckpt_vsteps == 0 or v == total_vsteps
            last = next((r for r in reversed(live.history) if "train/return" in r), None)
            if at_checkpoint and last is not None:
                log.info("%s: %d/%d steps, %d updates, return %.1f, suppression %s, %.0f steps/s", case,
                         trainer.env_steps, total_vsteps * n_envs, setup.agent.training_steps,
                         last["train/return"], _suppression_text(last), last["train/steps_per_s"])
            if checkpoint_dir is not None and at_checkpoint:
                checkpoint.save(checkpoint_dir, checkpoint.TrainingState(
                    spec=setup.spec, trainer=trainer.state_dict(), env_steps=trainer.env_steps,
                    history=live.history, torch_rng=checkpoint.capture_torch_rng()))
            if stop_after is not None and trainer.env_steps >= stop_after:
                break
    finally:
        bar.close()
        live.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    done = trainer.env_steps - start_steps
    log.info("%s: %d environment steps in %.0f s (%.0f steps/s; %.0f s of CPU), %d gradient updates; last suppression %s",
             case, done, wall, done / max(wall, 1e-9), cpu, setup.agent.training_steps,
             _suppression_text(live.history[-1]) if live.history else "-")
    return Outcome(setup, trainer.env_steps, setup.agent.training_steps, resumed_from, live.history, wall, cpu)
