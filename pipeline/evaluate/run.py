"""Evaluate one tremor case: every configured controller on the paired test episodes, then metrics.

The trained controller is evaluated once per training seed (``models/<case>/seed_<s>/``, the seeds
of ``train.seeds``); every seed and every baseline meets the same episodes. ``td7_generic`` is the
controller trained on the generic tremor ranges beside a patient-trained one
(``models/<case>/generic/seed_<s>/``, ``train.generic_baseline``), evaluated the same way. The case
``auto`` (the patient's identified tremor axes, ``sim.tremor``) is resolved once to its axes
(``Evaluation.axes``); outputs stay named by the case, and the summary names both. ``evaluate_case(case,
p, ...)`` returns an ``Evaluation`` (per-episode metric rows, summary with the statistics
across seeds × episodes, one episode's per-step series, optional animation frames);
``write_outputs`` writes it:

- ``metrics/<case>.json``            the headline, short names (DVC metrics; ``compact_metrics``)
- ``evaluation/<case>/summary.json`` everything: distributions, IQM with 95 % CIs, probabilities of
  improvement, each seed's median (docs/metrics.md)
- ``evaluation/<case>/episodes.csv`` one row per controller × training seed × episode × recording
- ``evaluation/<case>/arm.gif``      the arm and cables under the trained controller (first seed)
  beside its twin without the exoskeleton, with the tremor-axis traces (``pipeline.evaluate.animation``):
  the plotted recording's plotted episode, first ``gif_frames`` steps (if the renderer works here)
- ``evaluation/<case>/tremor_axis.csv``  the first tremor axis' angle under every controller
- ``plots/<case>/<controller>.csv``  one episode's per-step series (DVC plots; TD7: first seed)
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from pipeline.arm import JOINTS
from pipeline.errors import ConfigError, DataError
from pipeline.evaluate import rollout
from pipeline.evaluate.animation import episode_frames, write_gif
from pipeline.evaluate.config import EvaluateConfig, EvaluationParams
from pipeline.evaluate.controllers import ModelError, TorchScriptController, model_path
from pipeline.evaluate.episode import ACTUATORS, Episode, episode_metrics, seed_statistics, summarise
from pipeline.io import atomic_dir, write_json
from pipeline.sim.baselines import OBSERVATION_NEEDED, make_controller
from pipeline.sim.env_config import SimParts
from pipeline.sim.references import load_references
from pipeline.sim.tremor import AUTO_CASE, axis_mask, load_patient_tremor, resolve_case
from pipeline.train.config import reference_files

log = logging.getLogger(__name__)

#: The reference movement that shows a tremor axis best (for the plotted episode).
MOVEMENT_FOR_AXIS = {"SFE": "shoulder_flexion", "SAA": "shoulder_abduction", "SEIR": "shoulder_rotation",
                     "EFE": "elbow_flexion"}


@dataclasses.dataclass
class Evaluation:
    case: str  # the stage's case: tremor axes joined by '-', or auto
    config: EvaluateConfig
    recordings: list[str]
    rows: pd.DataFrame
    summary: dict[str, Any]
    series: dict[str, pd.DataFrame]  # controller → per-step series of the plotted episode
    frames: list[np.ndarray]  # animation frames (RGB uint8), may be empty
    train_seeds: list[int] = dataclasses.field(default_factory=list)  # the trained controller's seeds
    statistics: dict[str, Any] = dataclasses.field(default_factory=dict)  # episode.seed_statistics
    training_steps_per_s: float | None = None  # the training stage's last logged figure, if found
    axes: str = ""  # the tremor axes simulated, joined by '-' (case auto: the patient's); empty: case
    tremor: dict[str, Any] = dataclasses.field(default_factory=dict)  # the test episodes' tremor source

    def __post_init__(self) -> None:
        self.axes = self.axes or self.case

    def metrics_json(self) -> dict[str, Any]:
        """Everything the evaluation measured (``evaluation/<case>/summary.json``)."""
        return {"case": self.case, "axes": self.axes, "tremor": self.tremor, "ranges": self.config.ranges,
                "episodes_per_recording": self.config.episodes_per_recording, "seed": self.config.seed, "tremor_band_hz": list(self.config.tremor_band_hz),
                "train_seeds": self.train_seeds, "recordings": self.recordings,
                "training_steps_per_s": self.training_steps_per_s, "headline": self.compact_metrics(),
                "statistics": self.statistics, "controllers": self.summary}

    def compact_metrics(self) -> dict[str, Any]:
        """The DVC metrics (``metrics/<case>.json``), short names so ``dvc metrics show`` and
        ``dvc exp show`` fit a terminal: per controller (td7, td7_generic where evaluated, oracle,
        classical) ``red`` = IQM of the tremor-band power removed (%, mean over the case's tremor
        axes; predictive too where evaluated) and ``dev`` = IQM of the voluntary deviation (deg, worst
        joint); ``td7.sps`` = training environment steps/s."""
        out: dict[str, Any] = {}
        for ctrl in ("td7", "td7_generic", "oracle", "classical", "predictive"):
            st = self.statistics.get("iqm", {}).get(ctrl)
            if not st:
                continue
            out[ctrl] = {"red": _round(st["power_reduction_pct"]["iqm"], 2),
                         "dev": _round(st["voluntary_deviation_deg"]["iqm"], 3)}
        if "td7" in out and self.training_steps_per_s is not None:
            out["td7"]["sps"] = _round(self.training_steps_per_s, 1)
        return out


def _round(x: float | None, digits: int) -> float | None:
    return None if x is None or not np.isfinite(x) else round(float(x), digits)


def training_speed(root: Path, case: str) -> float | None:
    """The training stage's last logged environment steps/s for ``case`` (``dvclive/<case>.json``,
    key ``train.steps_per_s``, the median over seeds); None if it is not there."""
    path = root / "dvclive" / f"{case}.json"
    try:
        value = json.loads(path.read_text())["train"]["steps_per_s"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return float(value) if isinstance(value, (int, float)) else None


def sim_for(controller: str, parts: SimParts) -> SimParts:
    """The ``sim`` configuration of a controller's environment: recording i in env i; the baselines
    command cable forces (``action: force``, no residual), the classical controller reads only the
    sensor observation, the predictive one the paper's. Physics, randomisation and seeds are
    unchanged, so the episodes stay paired."""
    env = dataclasses.replace(parts.env, assignment="fixed")
    if controller not in TRAINED_CONTROLLERS:  # the baselines command cable forces, alone
        env = dataclasses.replace(env, action="force", residual="none")
    if controller in OBSERVATION_NEEDED:  # each reads its own observation, whatever TD7's
        observation = dataclasses.replace(env.observation, mode=OBSERVATION_NEEDED[controller])
        env = dataclasses.replace(env, observation=observation)
    return dataclasses.replace(parts, env=env)


#: The trained controllers and the directory of their models below ``models/<case>/``: the
#: generic-trained one's is named after its training tremor source (``pipeline.train.run.Member``).
TRAINED_CONTROLLERS = {"td7": "", "td7_generic": "generic"}


def build_controller(name: str, env: Any, case: str, models_dir: Path, train_seed: int | None = None) -> Any:
    """A baseline of ``pipeline.sim.baselines`` or the trained controller ``name`` of ``train_seed``
    (a ModelError where it was trained for another case or other tremor axes than ``env.case``)."""
    if name in TRAINED_CONTROLLERS:
        assert train_seed is not None, "the trained controller needs its training seed"
        path = model_path(models_dir, case, train_seed, TRAINED_CONTROLLERS[name])
        ctrl = TorchScriptController(path, int(env.single_observation_space.shape[0]), env.f_max, env.config.action,
                                     env.config.residual_base)
        trained_case = ctrl.meta.get("case")
        if trained_case is not None and trained_case != case:
            raise ModelError(ctrl.path, f"model was trained for case {trained_case!r}, not {case!r}")
        trained_axes = ctrl.meta.get("axes")
        if trained_axes is not None and trained_axes != env.case:
            raise ModelError(ctrl.path, f"model was trained on tremor axes {trained_axes!r}, the evaluation's are {env.case!r}")
        return ctrl
    return make_controller(name, env)


def _plot_recording(references: Sequence[Any], case: str) -> int:
    wanted = MOVEMENT_FOR_AXIS.get(case.split("-")[0])
    for i, r in enumerate(references):
        if r.movement == wanted:
            return i
    return 0


def series_frame(ep: Episode) -> pd.DataFrame:
    """Per-step series of one episode: angles deg, torques N·m, forces N, hand distance mm."""
    t = (np.arange(ep.steps) + 1) * ep.dt
    cols: dict[str, Any] = {"step": np.arange(ep.steps), "t_s": np.round(t, 6), "recording": ep.recording}
    q_ref = np.degrees(ep.q_ref)
    for j, name in enumerate(JOINTS):
        cols[f"{name}_ref_deg"] = q_ref[:, j]
        cols[f"{name}_deg"] = q_ref[:, j] + np.degrees(ep.deviation[:, j])
        cols[f"{name}_free_deg"] = q_ref[:, j] + np.degrees(ep.deviation_free[:, j])
        cols[f"tremor_torque_{name}_nm"] = ep.tremor_torque[:, j]
        cols[f"exo_torque_{name}_nm"] = ep.exo_torque[:, j]
    for a, name in enumerate(ACTUATORS):
        cols[f"force_{name}_n"] = ep.forces[:, a]
    cols["hand_dev_free_mm"] = 1e3 * np.linalg.norm(ep.hand_pos_free - ep.hand_ref, axis=1)
    cols["hand_dev_mm"] = 1e3 * np.linalg.norm(ep.hand_pos - ep.hand_ref, axis=1)
    cols["tremor_axis_deg"] = cols[f"{ep.case.split('-')[0]}_deg"]  # the y of `dvc plots show` (dvc.yaml)
    return pd.DataFrame(cols)


def _check_paired(plotted: dict[str, Episode]) -> None:
    """Every controller (and seed) met the same tremor and the same free twin (else the comparison is void)."""
    items = list(plotted.items())
    for name, ep in items[1:]:
        ref_name, ref = items[0]
        if not (np.array_equal(ep.tremor_torque, ref.tremor_torque) and np.allclose(ep.deviation_free, ref.deviation_free)):
            raise RuntimeError(f"episodes of {name!r} and {ref_name!r} are not paired: tremor or free twin differ")


def evaluate_case(
    case: str,
    p: EvaluationParams,
    root: Path = Path("."),
    models_dir: Path | None = None,
    references: Sequence[Any] | None = None,
    progress: bool = False,
) -> Evaluation:
    """Run every controller of ``evaluate.controllers`` on ``case`` (module docstring)."""
    cfg, sim, source = p.evaluate, p.sim, p.source
    axes = resolved_axes(case, sim.physics.tremor, source, sim.env.tremor_axes)
    models_dir = root / "models" if models_dir is None else models_dir
    seeds = list(p.train.seeds)
    for name in cfg.controllers:
        if name in TRAINED_CONTROLLERS:
            for s in seeds:
                model_path(models_dir, case, s, TRAINED_CONTROLLERS[name])  # fail before any rollout if a seed was not trained
    refs = list(references) if references is not None else load_references(reference_files(p, root))
    plot_ref = _plot_recording(refs, axes)

    runs = {name: (seeds if name in TRAINED_CONTROLLERS else [None]) for name in cfg.controllers}
    rows: list[dict[str, Any]] = []
    plotted: dict[str, Episode] = {}  # per controller (TD7: its first seed): the plotted episode
    paired: dict[str, Episode] = {}  # the plotted episode of every controller and seed
    bar = None
    if progress:
        total = sum(len(r) for r in runs.values()) * cfg.episodes_per_recording * len(refs)
        bar = tqdm(total=total, unit="ep", desc=f"evaluate {case}")
    animated = "td7" if "td7" in cfg.controllers else cfg.controllers[-1]
    for name in cfg.controllers:
        try:
            env = rollout.make_env(refs, sim_for(name, sim), axes, cfg)
        except ValueError as exc:
            raise ConfigError(source, f"sim: {exc}") from None
        try:
            for k, train_seed in enumerate(runs[name]):
                controller = build_controller(name, env, case, models_dir, train_seed)
                label = name if train_seed is None else f"{name} seed {train_seed}"
                for e in range(cfg.episodes_per_recording):
                    for ep in rollout.run_round(env, controller, cfg.seed + e, name, axes, e, refs,
                                                train_seed=train_seed):
                        rows.append(episode_metrics(ep, cfg))
                        if e == cfg.plot_episode and ep.recording == refs[plot_ref].name:
                            paired[label] = ep
                            if k == 0:
                                plotted[name] = ep
                    if bar is not None:
                        bar.update(len(refs))
        finally:
            env.close()
        log.info("%s on %s: %d episodes", name, axes, len(runs[name]) * cfg.episodes_per_recording * len(refs))
    if bar is not None:
        bar.close()
    _check_paired(paired)
    table = pd.DataFrame(rows)
    return Evaluation(case, cfg, [r.name for r in refs], table, summarise(table),
                      {k: series_frame(v) for k, v in plotted.items()},
                      animation_frames(plotted.get(animated), sim, cfg), train_seeds=seeds,
                      statistics=seed_statistics(table, axes, cfg.bootstrap_reps, cfg.seed),
                      training_steps_per_s=training_speed(root, case), axes=axes,
                      tremor=tremor_source(sim.physics.tremor, cfg.ranges))


def resolved_axes(case: str, tremor: Any, source: str | Path = "params.yaml", default_axes: str = "") -> str:
    """The tremor axes (joined by '-') that ``case`` stands for: itself, or for ``auto`` the
    patient's identified axes (``sim.tremor``, read once here; a wrist patient's ``patient_axes``,
    else ``default_axes``, ``sim.env.tremor_axes``); ConfigError naming ``source`` for an unknown
    axis or an ``auto`` without a patient's tremor."""
    try:
        axes = resolve_case(case, load_patient_tremor(tremor) if case == AUTO_CASE else None, default_axes)
        axis_mask(axes)
    except ValueError as exc:
        raise ConfigError(source, f"case {case!r}: {exc}") from None
    return axes


def tremor_source(tremor: Any, ranges: str) -> dict[str, Any]:
    """Where the evaluation episodes' tremor came from: ``source`` (generic or patient) of the
    ``ranges`` and, for patient, the ``patient`` subject."""
    src = tremor.source_for(ranges)
    return {"source": src, **({"patient": tremor.patient} if src == "patient" else {})}


def animation_frames(ep: Episode | None, sim: Any, cfg: EvaluateConfig) -> list[np.ndarray]:
    """The frames of ``evaluation/<case>/arm.gif`` (``pipeline.evaluate.animation``): the first
    ``cfg.gif_frames`` steps of ``ep``, ``cfg.gif_width`` × ``cfg.gif_height`` px. A renderer that
    fails (no pybullet here) leaves no frames and a warning, not a failed stage."""
    if ep is None or cfg.gif_frames <= 0:
        return []
    try:
        return episode_frames(ep, sim.physics, cfg.gif_frames, (cfg.gif_width, cfg.gif_height))
    except Exception as exc:  # pybullet missing or its renderer failing must not void the evaluation
        log.warning("no animation: the renderer failed (%s)", exc)
        return []


def write_outputs(ev: Evaluation, root: Path = Path("."), group: str = "", metrics_group: str | None = None,
                  dvc_views: bool = True) -> dict[str, Path]:
    """Write the case's outputs atomically (module docstring); returns their paths. ``group``: a
    sub-directory of each output directory (e.g. ``study/paper``); ``metrics_group``: the metrics'
    own (default: ``group``); ``dvc_views`` False: the evaluation directory only (no metrics, no plots)."""
    metrics_dir = root / "metrics" / (group if metrics_group is None else metrics_group)
    paths = {"metrics": metrics_dir / f"{ev.case}.json", "evaluation": root / "evaluation" / group / ev.case,
             "plots": root / "plots" / group / ev.case}
    with atomic_dir(paths["evaluation"]) as tmp:
        tmp.chmod(0o755)
        ev.rows.to_csv(tmp / EPISODES_FILE, index=False, float_format="%.6g")
        write_json(jsonable(ev.metrics_json()), tmp / SUMMARY_FILE)
        j = ev.axes.split("-")[0]
        first = next(iter(ev.series.values()))
        axis = pd.DataFrame({"step": first["step"], "t_s": first["t_s"], "reference_deg": first[f"{j}_ref_deg"]})
        for name, frame in ev.series.items():
            axis[f"{name}_deg"] = frame[f"{j}_deg"]
        axis.to_csv(tmp / "tremor_axis.csv", index=False, float_format="%.6g")
        if ev.frames:
            write_gif(tmp / "arm.gif", ev.frames, ev.config.gif_fps)
    if not dvc_views:
        return {"evaluation": paths["evaluation"]}
    with atomic_dir(paths["plots"]) as tmp:
        tmp.chmod(0o755)
        for name, frame in ev.series.items():
            frame.to_csv(tmp / f"{name}.csv", index=False, float_format="%.6g")
    write_json(jsonable(ev.compact_metrics()), paths["metrics"])
    return paths


def headline_lines(metrics: dict) -> list[str]:
    """One line per controller: IQM [95 % CI] of the tremor-band power removed per tremor axis, of the
    voluntary deviation, hand tremor and mean force; TD7's probabilities of improvement."""
    axes = (metrics.get("axes") or metrics["case"]).split("-")  # case auto: the patient's axes
    seeds = metrics.get("train_seeds") or []
    iqm = metrics["statistics"]["iqm"]
    named = metrics["case"] + (f" = {metrics['axes']}" if metrics.get("axes", metrics["case"]) != metrics["case"] else "")
    lines = [f"case {named} ({metrics['ranges']} ranges, {metrics['episodes_per_recording']} episode(s) × "
             f"{len(metrics['recordings'])} recording(s); TD7 seeds {seeds}); IQM [95 % CI] over seeds × episodes:"]

    def f(d: dict | None, digits: int = 1) -> str:
        if not d or d.get("iqm") is None:
            return "–"
        return f"{d['iqm']:.{digits}f} [{d['ci_low']:.{digits}f}, {d['ci_high']:.{digits}f}]"

    for ctrl, st in iqm.items():
        power = ", ".join(f"{j} {f(st.get(f'power_reduction_pct_{j}'))} %" for j in axes)
        lines.append(f"  {ctrl:>9}: tremor-band power removed {power}; voluntary deviation "
                     f"{f(st['voluntary_deviation_deg'], 2)}°; hand tremor RMS reduced {f(st['hand_tremor_reduction_pct'])} %; "
                     f"mean force {f(st['force_mean_n'])} N; diverged {metrics['controllers'][ctrl]['diverged_pct']:.0f} %")
    for name, block in metrics["statistics"]["improvement"].items():
        parts = [f"{col} {d['p']:.2f} [{d['ci_low']:.2f}, {d['ci_high']:.2f}]" for col, d in block.items()
                 if d.get("p") is not None]
        lines.append(f"  P(improvement) {name.replace('_', ' ')}: " + "; ".join(parts))
    return lines


#: The full results of one case, inside ``evaluation/<case>/``.
SUMMARY_FILE = "summary.json"
EPISODES_FILE = "episodes.csv"


def read_evaluation(case_dir: Path, missing: str = "the case was not evaluated") -> tuple[dict[str, Any], pd.DataFrame]:
    """The summary and the episode table ``write_outputs`` left in ``case_dir``; a DataError naming
    the file (``missing``: what its absence means) where one is absent or not valid JSON."""
    summary_file, episodes_file = case_dir / SUMMARY_FILE, case_dir / EPISODES_FILE
    for f in (summary_file, episodes_file):
        if not f.is_file():
            raise DataError(f, f"not found: {missing}")
    try:
        summary = json.loads(summary_file.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(summary_file, f"not valid JSON: {exc}") from None
    return summary, pd.read_csv(episodes_file)


def jsonable(x: Any) -> Any:
    """``x`` with numpy scalars as Python numbers (6 decimals) and non-finite values as None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not np.isfinite(x) else round(float(x), 6)
    if isinstance(x, np.integer):
        return int(x)
    return x
