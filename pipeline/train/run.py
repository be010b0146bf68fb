"""Train TD7 agents for tremor cases, several at once: environments, batched agent, loop, logging.

A *member* is one (case, seed) pair with its own agent and its own environment copies;
``train_members(members, p, ...)`` trains any list of them together as one batched agent
(``pipeline.agent.TD7``; members may have different cases as long as their observation and
action sizes agree), and ``train(case, p, ...)`` trains ``train.seeds`` of one case. It builds
each member's vector environment from the reference trajectories and ``p`` (the typed sections of
params.yaml, ``pipeline.train.config.training_params``), resumes from ``<checkpoint_dir>/state.pt`` when one is there, and runs the
budget (``train.steps`` environment steps per member) in chunks: every ``train.log_every`` steps
each member's finished episodes go to its dvclive directory and the progress bar, every
``train.checkpoint_every`` steps the whole training state (all members) is saved. Logged per
member and window (means over the episodes that ended in it):

- ``train/return``: episode return; ``train/reward/<term>``: mean per step of each reward term
- ``train/suppression/<axis>``: tremor-band (3-13 Hz) power removed on each tremor axis, %
  (median over episodes) -- deviation with the exoskeleton against the same tremor without it
- ``train/voluntary_rms_deg/<axis>``: RMS of the slow (< 2 Hz) deviation, deg
- ``train/force_n``: mean summed cable force, N; ``train/steps_per_s`` (all members together);
  ``train/updates``; losses of the member's last update
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from dvclive import Live as DvcLive
from tqdm import tqdm

from pipeline.agent import TD7, TD7Config, Trained, Trainer
from pipeline.errors import ConfigError
from pipeline.sim.actions import CableForces
from pipeline.sim.baselines import BASELINE_OF_MODE, make_controller
from pipeline.sim.env_config import SimParts
from pipeline.sim.references import Reference, load_references, movement_groups
from pipeline.sim.vector_env import make_vector_env
from pipeline.train import state as checkpoint
from pipeline.train.config import RESUMABLE_FIELDS, TrainConfig, TrainingParams, case_axes, reference_files
from pipeline.train.episodes import EpisodeStats, EpisodeSummary

log = logging.getLogger(__name__)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name not in ("cpu", "cuda") and not name.startswith("cuda:"):
        raise ConfigError("params.yaml", f"train.device must be auto, cpu or cuda, got {name!r}")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError("params.yaml", f"train.device={name} but CUDA is not available on this machine")
    return torch.device(name)


def _references_id(refs: list[Reference]) -> list[str]:
    return [f"{r.name}:{r.n_samples}:{hashlib.sha1(np.ascontiguousarray(r.q_ref).tobytes()).hexdigest()[:12]}" for r in refs]


def _movement_group(info: dict[str, Any]) -> Any:
    return info.get("group")  # one replay sub-buffer per movement (per_group_replay)


def _one_group(info: dict[str, Any]) -> None:
    return None  # a single replay buffer


@dataclass(frozen=True)
class Member:
    """One agent of a training batch: a tremor case, a training seed and, where it is not
    ``sim.tremor.source``, the tremor source of its training episodes (``generic``: the controller
    trained on the generic ranges beside patient-trained ones, ``train.generic_baseline``)."""

    case: str
    seed: int
    tremor_source: str = ""  # empty: sim.tremor.source

    @property
    def directory(self) -> str:
        """``seed_<seed>``, or ``<tremor_source>/seed_<seed>``: the member's directory below the case's."""
        seed_dir = f"seed_{self.seed}"
        return f"{self.tremor_source}/{seed_dir}" if self.tremor_source else seed_dir

    @property
    def name(self) -> str:
        """``<case>/<directory>``: the member's directory below models/ and dvclive/."""
        return f"{self.case}/{self.directory}"


def case_members(case: str, seeds: Sequence[int], generic_baseline: bool = False) -> list[Member]:
    """The members that train ``case`` with each of ``seeds``; with ``generic_baseline``, the same
    seeds once more on the generic tremor ranges."""
    members = [Member(case, int(s)) for s in seeds]
    return members + ([Member(case, int(s), GENERIC) for s in seeds] if generic_baseline else [])


#: The tremor source of the generic-trained baseline members (pipeline.sim.tremor.SOURCES).
GENERIC = "generic"


def member_sim(sim: SimParts, member: Member) -> SimParts:
    """The ``sim`` configuration of ``member``'s environments: ``sim`` itself, or with the member's
    tremor source for the training ranges (the test ranges keep ``sim.tremor``'s, so that case
    ``auto`` still resolves to the patient's axes)."""
    if not member.tremor_source:
        return sim
    tremor = sim.physics.tremor
    tremor = dataclasses.replace(tremor, test_source=tremor.test_source or tremor.source, source=member.tremor_source)
    return dataclasses.replace(sim, physics=dataclasses.replace(sim.physics, tremor=tremor))


class PolicyActionTeacher:
    """A baseline whose cable commands are given in the policy's action space (the environment's
    action map's ``policy_action``: the same with cable-force actions, joint torques with ``torque``)."""

    def __init__(self, baseline: Any):
        self.baseline = baseline

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        return env.actions.policy_action(self.baseline.act(obs, env), env)


def make_teacher(name: str, env: Any, drift_weight: float = 0.0) -> Any:
    """The baseline ``name`` (``train.teacher``; ``baseline``: the observation mode's own) for the
    agent's ``Teacher`` interface, on a member's (unwrapped) environment, acting in the policy's
    action space."""
    env = env.unwrapped
    name = BASELINE_OF_MODE[env.config.observation.mode] if name == "baseline" else name
    kw = {"drift_weight": drift_weight} if drift_weight and name in ("oracle", "predictive") else {}
    baseline = make_controller(name, env, **kw)
    return baseline if isinstance(env.actions, CableForces) else PolicyActionTeacher(baseline)


@dataclass
class Setup:
    """Everything one batched training run is made of; member k is ``members[k]``."""

    members: list[Member]
    cfg: TrainConfig
    agent_cfg: TD7Config
    sim: SimParts
    references: list[Reference]
    trainer: Trainer
    device: torch.device
    spec: dict[str, Any]  # what the checkpoint fingerprint covers

    @property
    def agent(self) -> TD7:
        return self.trainer.agent

    def env(self, k: int) -> EpisodeStats:
        """Member ``k``'s vector environment (wrapped in EpisodeStats; replaced on resume)."""
        return self.trainer.envs[k]


def build(members: Sequence[Member], p: TrainingParams, references: list[Reference]) -> Setup:
    """Environments (each wrapped in EpisodeStats), batched agent and trainer for ``members``."""
    members = list(members)
    source = p.source
    if not members or len(set(members)) != len(members):
        raise ConfigError(source, f"members to train must be distinct (case, seed) pairs, got {[m.name for m in members]}")
    cfg, agent_cfg, sim = p.train, p.agent, p.sim
    torch.set_num_threads(cfg.threads)
    device = resolve_device(cfg.device)
    envs = []
    for m in members:
        if m.case != "auto":  # auto: the patient's identified axes (sim.tremor), resolved by the env
            case_axes(m.case)
        try:
            env = make_vector_env(references, member_sim(sim, m), cfg.num_envs, ranges=cfg.ranges, seed=m.seed,
                                  case=m.case, assignment=cfg.assignment)
        except ValueError as exc:
            raise ConfigError(source, f"sim/train: {exc}") from None
        axes = case_axes(env.case)
        envs.append(EpisodeStats(env, axes, rate_hz=1.0 / env.unwrapped.dt if hasattr(env, "unwrapped") else 40.0))
    shapes = {(m.name, e.single_observation_space.shape, e.single_action_space.shape) for m, e in zip(members, envs)}
    if len({(o, a) for _, o, a in shapes}) != 1:
        raise ConfigError(source, f"members trained together need equal observation and action sizes, got {sorted(shapes)}")
    obs_dim = int(envs[0].single_observation_space.shape[0])
    action_dim = int(envs[0].single_action_space.shape[0])
    n_groups = len(movement_groups(references))
    seeds = [m.seed for m in members]
    # the budget only enters the agent through the noise decay schedule
    agent = TD7(obs_dim, action_dim, agent_cfg, seeds=seeds, n_groups=n_groups, device=device,
                total_env_steps=cfg.steps if agent_cfg.noise_decay else None)
    teachers = None if cfg.teacher == "none" else [make_teacher(cfg.teacher, e, cfg.teacher_drift_weight) for e in envs]
    trainer = Trainer(envs, agent, seeds=seeds, group_fn=_movement_group if agent_cfg.per_group_replay else _one_group,
                      teachers=teachers)
    spec = {
        "cases": [m.case for m in members], "seeds": seeds,
        **({"tremor_sources": [m.tremor_source for m in members]} if any(m.tremor_source for m in members) else {}), "obs_dim": obs_dim, "action_dim": action_dim,
        "n_groups": n_groups, "agent": dataclasses.asdict(agent_cfg), "sim": dataclasses.asdict(sim),
        # the members are checked on their own (a clearer message than a fingerprint difference)
        "train": {k: v for k, v in dataclasses.asdict(cfg).items() if k not in RESUMABLE_FIELDS | {"seeds"}},
        "references": _references_id(references),
    }
    # noise decay is scheduled over the budget: a checkpoint only fits a run with the same budget
    if agent_cfg.noise_decay:
        spec["train"]["steps"] = cfg.steps
    return Setup(members, cfg, agent_cfg, sim, references, trainer, device, spec)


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
    """dvclive curves (``<dir>/plots/metrics/**.tsv``) whose history lives in the training state.

    The history is replayed on resume. No ``metrics.json`` summary is written beside the curves (the
    stage writes one compact summary per case), so a directory of members' curves holds curves only.
    """

    def __init__(self, directory: Path | None, history: list[dict[str, float]]):
        self.live = None
        if directory is not None:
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



# ------------------------------------------------------------------------------------------- run
@dataclass
class Outcome:
    """What a finished run hands to the stage; per-member lists follow ``setup.members``."""

    setup: Setup
    env_steps: int  # per member
    training_steps: list[int]  # gradient updates of each member
    resumed_from: int | None
    histories: list[list[dict[str, float]]]  # logged rows of each member
    wall_s: float  # of this invocation
    cpu_s: float  # CPU time of this process during it (≈ wall time on an idle machine, one thread)


def _suppression_text(row: dict[str, float]) -> str:
    parts = [f"{k.rsplit('/', 1)[1]} {v:.0f}%" for k, v in row.items() if k.startswith("train/suppression/")]
    return ", ".join(parts) or "-"


def _resume(setup: Setup, checkpoint_dir: Path) -> checkpoint.TrainingState | None:
    """Load ``checkpoint_dir``'s state into ``setup`` (None where there is none)."""
    saved = checkpoint.load(checkpoint_dir, setup.spec, map_location=setup.device)
    if saved is None:
        return None
    try:
        setup.trainer.load_state_dict(saved.trainer)
    except (ValueError, KeyError, RuntimeError) as exc:
        raise ConfigError(Path(checkpoint_dir) / checkpoint.STATE_FILE,
                          f"checkpoint does not fit this run ({exc}); delete it to train afresh") from None
    checkpoint.restore_torch_rng(saved.torch_rng)
    return saved


def train_members(
    members: Sequence[Member],
    p: TrainingParams,
    references: list[Reference] | None = None,
    checkpoint_dir: str | Path | None = None,
    live_dirs: Sequence[str | Path] | None = None,
    progress: bool = True,
    stop_after: int | None = None,
) -> Outcome:
    """Train ``members`` together to the budget, resuming from ``checkpoint_dir`` (None: no checkpoints).

    ``live_dirs[k]`` receives member k's dvclive curves (None: no curves). ``references`` default to
    the files named by ``reference_files``. ``stop_after`` (environment steps per member) ends the
    run early, as a kill would (used by tests and benchmarks).
    """
    if references is None:
        references = load_references(reference_files(p))
    setup = build(members, p, references)
    members = setup.members
    if live_dirs is not None and len(live_dirs) != len(members):
        raise ValueError(f"{len(live_dirs)} dvclive directories for {len(members)} members")
    cfg, trainer, agent = setup.cfg, setup.trainer, setup.agent
    n_envs, k_members = cfg.num_envs, len(members)
    total_vsteps = math.ceil(cfg.steps / n_envs)
    log_vsteps = max(1, math.ceil(cfg.log_every / n_envs))
    ckpt_vsteps = max(1, math.ceil(cfg.checkpoint_every / n_envs))
    label = ", ".join(m.name for m in members) if len(members) <= 4 else (
        f"{len(members)} members ({'+'.join(dict.fromkeys(m.case for m in members))} × seeds "
        f"{sorted({m.seed for m in members})})")

    histories: dict[str, list[dict[str, float]]] = {m.name: [] for m in members}
    resumed_from = None
    if checkpoint_dir is not None:
        saved = _resume(setup, Path(checkpoint_dir))
        if saved is not None:
            histories.update(saved.history)
            resumed_from = saved.env_steps
            log.info("%s: resumed from %s at %d environment steps", label, checkpoint_dir, saved.env_steps)
    log.info("%s: training %d environment steps per member (%d members × %d envs × %d steps) on %s, "
             "%d torch thread(s); obs %d, %d actuators, %d reference recordings in %d movement groups",
             label, cfg.steps, k_members, n_envs, total_vsteps, setup.device, cfg.threads, setup.spec["obs_dim"],
             setup.spec["action_dim"], len(references), setup.spec["n_groups"])
    if trainer.vector_steps < total_vsteps and trainer.env_steps < setup.agent_cfg.start_steps:
        log.info("%s: %d random-action steps fill each replay before training starts", label, setup.agent_cfg.start_steps)

    lives = [Live(Path(live_dirs[k]) if live_dirs is not None else None, histories[m.name])
             for k, m in enumerate(members)]
    windows = [Window() for _ in members]

    def on_event(event) -> None:
        if isinstance(event, Trained):
            windows[event.member].losses = {k: float(v) for k, v in event.metrics.items()}

    t0, c0 = time.perf_counter(), time.process_time()
    start_steps = trainer.env_steps
    bar = tqdm(total=total_vsteps * n_envs * k_members, initial=trainer.env_steps * k_members, unit="step",
               unit_scale=True, desc=f"train {members[0].case}" + (f" ×{k_members}" if k_members > 1 else ""),
               disable=not progress, mininterval=2.0, dynamic_ncols=True)
    last_log_t, last_log_steps = t0, trainer.env_steps
    try:
        while trainer.vector_steps < total_vsteps:
            v = trainer.vector_steps
            target = min(total_vsteps, (v // log_vsteps + 1) * log_vsteps, (v // ckpt_vsteps + 1) * ckpt_vsteps)
            if stop_after is not None:
                target = min(target, max(v + 1, math.ceil(stop_after / n_envs)))
            trainer.run(target - v, on_event)
            bar.update(trainer.env_steps * k_members - bar.n)
            for k in range(k_members):
                windows[k].episodes.extend(setup.env(k).drain())
            v = trainer.vector_steps
            if v % log_vsteps == 0 or v == total_vsteps:
                now = time.perf_counter()
                rate = k_members * (trainer.env_steps - last_log_steps) / max(now - last_log_t, 1e-9)
                last_log_t, last_log_steps = now, trainer.env_steps
                updates = np.asarray(agent.training_steps)
                for k, m in enumerate(members):
                    row = {"step": float(trainer.env_steps), **windows[k].row(), "train/steps_per_s": rate,
                           "train/updates": float(updates[k])}
                    lives[k].log(row)
                    log.debug("%s: %s", m.name, row)
                first = lives[0].history[-1]
                if "train/return" in first:
                    bar.set_postfix_str(f"{members[0].name} return {first['train/return']:.1f}, "
                                        f"suppression {_suppression_text(first)}")
                windows = [Window() for _ in members]
            at_checkpoint = v % ckpt_vsteps == 0 or v == total_vsteps
            if at_checkpoint:
                for k, m in enumerate(members):
                    last = next((r for r in reversed(lives[k].history) if "train/return" in r), None)
                    if last is not None:
                        log.info("%s: %d/%d steps, %d updates, return %.1f, suppression %s, %.0f steps/s (all members)",
                                 m.name, trainer.env_steps, total_vsteps * n_envs, int(agent.training_steps[k]),
                                 last["train/return"], _suppression_text(last), last["train/steps_per_s"])
            if checkpoint_dir is not None and at_checkpoint:
                checkpoint.save(checkpoint_dir, checkpoint.TrainingState(
                    spec=setup.spec, trainer=trainer.state_dict(), env_steps=trainer.env_steps,
                    history={m.name: lives[k].history for k, m in enumerate(members)},
                    torch_rng=checkpoint.capture_torch_rng()))
            if stop_after is not None and trainer.env_steps >= stop_after:
                break
    finally:
        bar.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    done = trainer.env_steps - start_steps
    updates = [int(u) for u in np.asarray(agent.training_steps)]
    log.info("%s: %d environment steps per member in %.0f s (%.0f steps/s over all members; %.0f s of CPU), "
             "%s gradient updates", label, done, wall, k_members * done / max(wall, 1e-9), cpu, updates)
    return Outcome(setup, trainer.env_steps, updates, resumed_from, [lv.history for lv in lives], wall, cpu)


def train(
    case: str,
    p: TrainingParams,
    references: list[Reference] | None = None,
    checkpoint_dir: str | Path | None = None,
    live_dir: str | Path | None = None,
    progress: bool = True,
    stop_after: int | None = None,
) -> Outcome:
    """Train ``train.seeds`` of ``case`` together (``train_members``); curves in ``live_dir/seed_<s>/``."""
    members = case_members(case, p.train.seeds)
    live_dirs = None if live_dir is None else [Path(live_dir) / f"seed_{m.seed}" for m in members]
    return train_members(members, p, references, checkpoint_dir, live_dirs, progress, stop_after)
