"""Typed configuration of the evaluation (``evaluate:`` in params.yaml, ``conf/evaluate/default.yaml``).

``evaluation_params(params)`` types, once, every section an evaluation reads: the training run's
(``pipeline.train.config.TrainingParams``: its seeds, references and simulation) and ``evaluate``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from pipeline.config import section, typed
from pipeline.errors import ConfigError
from pipeline.sim.randomisation import RANGE_SETS
from pipeline.train.config import TrainingParams, training_params

#: Controller names the evaluation knows: the trained policy and the baselines of pipeline.sim.baselines,
#: and td7_generic: the policy trained on the generic tremor ranges beside a patient-trained one
#: (train.generic_baseline; experiment=patient).
KNOWN_CONTROLLERS = ("td7", "none", "oracle", "classical", "td7_generic", "predictive")  # predictive: paper observation only


@dataclasses.dataclass
class EvaluateConfig:
    episodes_per_recording: int  # episodes per reference recording (paper: 100)
    controllers: list[str]
    seed: int  # evaluation seeds: seed + episode; disjoint from training seeds
    ranges: str  # randomisation ranges (docs/model.md §4.3): test (out of the training distribution) or beyond
    tremor_band_hz: list[float]
    voluntary_cutoff_hz: float  # interference = RMS of the deviation below this frequency
    welch_segment: int  # samples per Welch segment (3.2 s at 40 Hz, 0.31 Hz resolution)
    plot_episode: int  # which episode's per-step series go to plots/<case>/
    bootstrap_reps: int  # stratified-bootstrap replicates of each confidence interval (docs/metrics.md)
    gif_frames: int  # animation length in control steps (0: no GIF)
    gif_width: int  # px (pipeline.evaluate.animation's layout)
    gif_height: int
    gif_fps: int

    def __post_init__(self) -> None:
        problems = []
        if self.episodes_per_recording < 1:
            problems.append(f"episodes_per_recording must be ≥ 1, got {self.episodes_per_recording}")
        unknown = [c for c in self.controllers if c not in KNOWN_CONTROLLERS]
        if unknown or not self.controllers:
            problems.append(f"controllers must be a non-empty subset of {list(KNOWN_CONTROLLERS)}, got {self.controllers}")
        if self.ranges not in RANGE_SETS:
            problems.append(f"ranges must be one of {list(RANGE_SETS)}, got {self.ranges!r}")
        if len(set(self.controllers)) != len(self.controllers):
            problems.append(f"controllers are listed twice: {self.controllers}")
        if len(self.tremor_band_hz) != 2 or not 0 < self.tremor_band_hz[0] < self.tremor_band_hz[1]:
            problems.append(f"tremor_band_hz must be [low, high] with 0 < low < high, got {self.tremor_band_hz}")
        if self.voluntary_cutoff_hz <= 0:
            problems.append(f"voluntary_cutoff_hz must be > 0, got {self.voluntary_cutoff_hz}")
        if self.welch_segment < 8:
            problems.append(f"welch_segment must be ≥ 8 samples, got {self.welch_segment}")
        if self.bootstrap_reps < 100:
            problems.append(f"bootstrap_reps must be ≥ 100, got {self.bootstrap_reps}")
        if min(self.gif_frames, self.gif_width, self.gif_height, self.gif_fps) < 0:
            problems.append("gif_* must be ≥ 0")
        if problems:
            raise ConfigError("evaluate config", "; ".join(problems))


@dataclasses.dataclass
class EvaluationParams(TrainingParams):
    """The training run's sections and ``evaluate``, typed and checked (``evaluation_params``)."""

    evaluate: EvaluateConfig


def evaluation_params(params: dict[str, Any], source: str | Path = "params.yaml") -> EvaluationParams:
    """``EvaluationParams`` from the whole params.yaml ``params``; ConfigError naming ``source``."""
    cfg = typed(EvaluateConfig, section(params, "evaluate", source), source, "evaluate")
    if cfg.plot_episode >= cfg.episodes_per_recording:
        raise ConfigError(source, f"evaluate.plot_episode={cfg.plot_episode} must be < episodes_per_recording={cfg.episodes_per_recording}")
    return EvaluationParams(**vars(training_params(params, source)), evaluate=cfg)
