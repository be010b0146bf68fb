"""Evaluate one tremor case: every configured controller on the paired test episodes, then metrics.

``evaluate_case(case, params, ...)`` returns an ``Evaluation`` (per-episode metric rows, summary,
one episode's per-step series, optional animation frames); ``write_outputs`` writes it:

- ``metrics/<case>.json``          distributions per controller (DVC metrics)
- ``evaluation/<case>/episodes.csv``  one row per controller × episode × recording
- ``evaluation/<case>/arm.gif``     the arm and cables under the trained controller: the first
  recording's plotted episode, first ``gif_frames`` steps (if the renderer works here)
- ``plots/<case>/<controller>.csv`` one episode's per-step series (DVC plots)
- ``plots/<case>/tremor_axis.csv``  the first tremor axis' angle under every controller
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.arm import JOINTS
from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.evaluate import rollout
from pipeline.evaluate.config import EvaluateConfig
from pipeline.evaluate.controllers import TorchScriptController, model_path
from pipeline.evaluate.episode import ACTUATORS, Episode, episode_metrics, summarise

log = logging.getLogger(__name__)

#: The reference movement that shows a tremor axis best (for the plotted episode).
MOVEMENT_FOR_AXIS = {"SFE": "shoulder_flexion", "SAA": "shoulder_abduction", "SEIR": "shoulder_rotation",
                     "EFE": "elbow_flexion"}


@dataclasses.dataclass
class Evaluation:
    case: str
    config: EvaluateConfig
    recordings: list[str]
    rows: pd.DataFrame
    summary: dict[str, Any]
    series: dict[str, pd.DataFrame]  # controller → per-step series of the plotted episode
    frames: list[np.ndarray]  # animation frames (RGB uint8), may be empty

    def metrics_json(self) -> dict[str, Any]:
        j = self.case.split("-")[0]
        head = {}
        for ctrl, c in self.summary.items():
            head[f"{ctrl}_power_reduction_pct_{j}_median"] = c.get(f"power_reduction_pct_{j}", {}).get("median")
            head[f"{ctrl}_voluntary_deviation_deg_median"] = c["voluntary_deviation_deg"]["median"]
            head[f"{ctrl}_diverged_pct"] = c["diverged_pct"]
        return {"case": self.case, "ranges": self.config.ranges, "episodes_per_recording": self.config.episodes_per_recording,
                "seed": self.config.seed, "tremor_band_hz": list(self.config.tremor_band_hz),
                "recordings": self.recordings, "headline": head, "controllers": self.summary}


def reference_files(params: dict[str, Any], root: Path, source: str | Path) -> list[Path]:
    """The reference files the case was trained on: the training stage's own rule
    (``<root>/<train.reference_dir>/<subject>.parquet`` for ``train.subjects`` or ``data.subjects``)."""
    from pipeline.train.config import TrainConfig
    from pipeline.train.run import reference_files as training_reference_files

    cfg = typed(TrainConfig, params.get("train") or {}, source, "train")
    return training_reference_files(cfg, params, root)


def sim_for(controller: str, sim: Any) -> Any:
    """The typed ``sim`` config (``pipeline.sim.vector_env.SimParts``) for a controller's environment:
    recording i in env i; the classical controller reads only the sensor observation. Physics,
    randomisation and seeds are unchanged, so the episodes stay paired. ``sim``: the params.yaml
    section (parsed here) or SimParts (parsed once, reused: parsing costs ~1 s)."""
    from pipeline.sim.vector_env import sim_parts

    parts = sim_parts(sim)
    env = dataclasses.replace(parts.env, assignment="fixed")
    if controller == "classical":
        env = dataclasses.replace(env, observation=dataclasses.replace(env.observation, mode="sensor"))
    return dataclasses.replace(parts, env=env)


def build_controller(name: str, env: Any, case: str, models_dir: Path) -> Any:
    if name == "td7":
        ctrl = TorchScriptController(model_path(models_dir, case), int(env.single_observation_space.shape[0]), env.f_max)
        trained_case = ctrl.meta.get("case")
        if trained_case is not None and trained_case != case:
            from pipeline.evaluate.controllers import ModelError

            raise ModelError(ctrl.path, f"model was trained for case {trained_case!r}, not {case!r}")
        return ctrl
    from pipeline.sim.baselines import make_controller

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
    cols["hand_dev_mm"] = 1e3 * np.linalg.norm(ep.hand_pos - ep.hand_ref, axis=1)  # last: DVC's default y
    return pd.DataFrame(cols)


def _check_paired(plotted: dict[str, Episode]) -> None:
    """Every controller met the same tremor and the same free twin (else the comparison is void)."""
    items = list(plotted.items())
    for name, ep in items[1:]:
        ref_name, ref = items[0]
        if not (np.array_equal(ep.tremor_torque, ref.tremor_torque) and np.allclose(ep.deviation_free, ref.deviation_free)):
            raise RuntimeError(f"episodes of {name!r} and {ref_name!r} are not paired: tremor or free twin differ")


def evaluate_case(
    case: str,
    params: dict[str, Any],
    root: Path = Path("."),
    models_dir: Path | None = None,
    references: Sequence[Any] | None = None,
    source: str | Path = "params.yaml",
    progress: bool = False,
) -> Evaluation:
    """Run every controller of ``evaluate.controllers`` on ``case`` (module docstring)."""
    from pipeline.sim.references import load_references
    from pipeline.sim.tremor import axis_mask

    cfg = typed(EvaluateConfig, section(params, "evaluate", source), source, "evaluate")
    try:
        axis_mask(case)
    except ValueError as exc:
        raise ConfigError(source, f"case {case!r}: {exc}") from None
    if cfg.plot_episode >= cfg.episodes_per_recording:
        raise ConfigError(source, f"evaluate.plot_episode={cfg.plot_episode} must be < episodes_per_recording={cfg.episodes_per_recording}")
    models_dir = root / "models" if models_dir is None else models_dir
    if "td7" in cfg.controllers:
        model_path(models_dir, case)  # fail before any rollout if the case was not trained
    refs = list(references) if references is not None else load_references(reference_files(params, root, source))
    try:
        from pipeline.sim.vector_env import sim_parts

        sim = sim_parts(params.get("sim", {}) or {})
    except ValueError as exc:
        raise ConfigError(source, f"sim: {exc}") from None
    plot_ref = _plot_recording(refs, case)

    rows: list[dict[str, Any]] = []
    plotted: dict[str, Episode] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(cfg.controllers) * cfg.episodes_per_recording * len(refs), unit="ep", desc=f"evaluate {case}")
    animated = "td7" if "td7" in cfg.controllers else cfg.controllers[-1]
    grabber = FrameGrabber(cfg.gif_frames, (cfg.gif_width, cfg.gif_height))
    for name in cfg.controllers:
        try:
            env = rollout.make_env(refs, sim_for(name, sim), case, cfg, render=cfg.gif_frames > 0 and name == animated)
        except ValueError as exc:
            raise ConfigError(source, f"sim: {exc}") from None
        try:
            controller = build_controller(name, env, case, models_dir)
            for e in range(cfg.episodes_per_recording):
                grab = grabber if (name == animated and e == cfg.plot_episode and cfg.gif_frames > 0) else None
                for ep in rollout.run_round(env, controller, cfg.seed + e, name, case, e, refs, on_step=grab):
                    rows.append(episode_metrics(ep, cfg))
                    if e == cfg.plot_episode and ep.recording == refs[plot_ref].name:
                        plotted[name] = ep
                if bar is not None:
                    bar.update(len(refs))
        finally:
            env.close()
        log.info("%s on %s: %d episodes", name, case, cfg.episodes_per_recording * len(refs))
    if bar is not None:
        bar.close()
    _check_paired(plotted)
    table = pd.DataFrame(rows)
    return Evaluation(case, cfg, [r.name for r in refs], table, summarise(table),
                      {k: series_frame(v) for k, v in plotted.items()}, grabber.frames)


class FrameGrabber:
    """``on_step`` callback: the environment's rendering of env 0 for the first ``n`` steps, resized
    to ``size`` (width, height) px. A renderer that fails (no pybullet here) leaves no frames and a
    warning, not a failed stage."""

    def __init__(self, n: int, size: tuple[int, int]):
        self.n, self.size, self.frames, self.failed = n, size, [], False

    def __call__(self, env: Any, step: int) -> None:
        if self.failed or step > self.n:
            return
        try:
            from PIL import Image

            frame = Image.fromarray(np.asarray(env.render()[0], dtype=np.uint8)).resize(self.size, Image.LANCZOS)
            self.frames.append(np.asarray(frame))
        except Exception as exc:  # pybullet missing or its renderer failing must not void the evaluation
            log.warning("no animation: the environment's renderer failed (%s)", exc)
            self.failed, self.frames = True, []


def write_outputs(ev: Evaluation, root: Path = Path(".")) -> dict[str, Path]:
    """Write the case's outputs atomically (module docstring); returns their paths."""
    from pipeline.io import atomic_dir, write_json

    paths = {"metrics": root / "metrics" / f"{ev.case}.json", "evaluation": root / "evaluation" / ev.case,
             "plots": root / "plots" / ev.case}
    with atomic_dir(paths["evaluation"]) as tmp:
        tmp.chmod(0o755)
        ev.rows.to_csv(tmp / "episodes.csv", index=False, float_format="%.6g")
        if ev.frames:
            import imageio.v2 as imageio

            imageio.mimsave(tmp / "arm.gif", ev.frames, duration=1.0 / max(1, ev.config.gif_fps), loop=0)
    with atomic_dir(paths["plots"]) as tmp:
        tmp.chmod(0o755)
        for name, frame in ev.series.items():
            frame.to_csv(tmp / f"{name}.csv", index=False, float_format="%.6g")
        j = ev.case.split("-")[0]
        first = next(iter(ev.series.values()))
        axis = pd.DataFrame({"step": first["step"], "t_s": first["t_s"], "reference_deg": first[f"{j}_ref_deg"]})
        for name, frame in ev.series.items():
            axis[f"{name}_deg"] = frame[f"{j}_deg"]
        axis.to_csv(tmp / "tremor_axis.csv", index=False, float_format="%.6g")
    write_json(jsonable(ev.metrics_json()), paths["metrics"])
    return paths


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
