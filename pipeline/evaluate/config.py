"""Typed configuration of the evaluation (``evaluate:`` in params.yaml, ``conf/evaluate/default.yaml``)."""

from __future__ import annotations

import dataclasses

from pipeline.errors import ConfigError
from pipeline.sim.randomisation import RANGE_SETS

#: Controller names the evaluation knows: the trained policy and the baselines of pipeline.sim.baselines,
#: and td7_generic: the policy trained on the generic tremor ranges beside a patient-trained one
#: (train.generic_baseline; experiment=patient).
DEFAULT_CONTROLLERS = ("td7", "none", "oracle", "classical")
KNOWN_CONTROLLERS = (*DEFAULT_CONTROLLERS, "td7_generic", "predictive")  # predictive: paper observation only


@dataclasses.dataclass
class EvaluateConfig:
    episodes_per_recording: int = 2  # episodes per reference recording (paper: 100)
    controllers: list[str] = dataclasses.field(default_factory=lambda: list(DEFAULT_CONTROLLERS))
    seed: int = 10_000  # evaluation seeds: seed + episode; disjoint from training seeds
    ranges: str = "test"  # randomisation ranges (docs/model.md §4.3): test (out of the training distribution) or beyond
    tremor_band_hz: list[float] = dataclasses.field(default_factory=lambda: [3.0, 13.0])
    voluntary_cutoff_hz: float = 2.0  # interference = RMS of the deviation below this frequency
    welch_segment: int = 128  # samples per Welch segment (3.2 s at 40 Hz, 0.31 Hz resolution)
    plot_episode: int = 0  # which episode's per-step series go to plots/<case>/
    bootstrap_reps: int = 2000  # stratified-bootstrap replicates of each confidence interval (docs/metrics.md)
    gif_frames: int = 80  # animation length in control steps (0: no GIF)
    gif_width: int = 640  # px (pipeline.evaluate.animation's layout)
    gif_height: int = 480
    gif_fps: int = 20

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
