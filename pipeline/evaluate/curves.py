"""Training curves from the train stage's dvclive logs, and where they stop improving.

Reads ``<live_dir>/<case>/seed_<s>/plots/metrics/train/suppression/<axis>.tsv`` and
``.../train/voluntary_rms_deg/<axis>.tsv`` (dvclive's ``step``-indexed TSVs; ``step``: environment
steps per seed) for every tremor axis of a case. Per seed and logged step, the case's suppression is
the mean over its tremor axes of the tremor-band (3-13 Hz) power removed, %, and its voluntary
deviation the worst tremor axis's RMS of the < 2 Hz deviation, deg (both as logged: medians over the
episodes that ended in the logging window). The median over seeds is taken on the steps every seed
logged.

Where the median stops improving (``plateau_step``): the median curve is smoothed with a centred
running mean of ``PLATEAU_WINDOW`` logged points; the plateau is the first logged step after which the
smoothed median never rises more than ``PLATEAU_TOLERANCE_PCT`` percentage points above its value there.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

from pipeline.errors import DataError  # noqa: E402

#: dvclive metric directories (under ``plots/metrics/``) of the two curves.
SUPPRESSION_METRIC = "train/suppression"
DEVIATION_METRIC = "train/voluntary_rms_deg"
#: The plateau rule: running-mean width, logged points, and the improvement that still counts, pp.
PLATEAU_WINDOW = 5
PLATEAU_TOLERANCE_PCT = 1.0

_SEED_DIR = re.compile(r"seed_(\d+)$")


@dataclass(frozen=True)
class CaseCurves:
    """One case's training curves: rows are logged environment steps per seed, columns training seeds."""

    case: str
    suppression_pct: pd.DataFrame
    """Tremor-band power removed, %, mean over the case's tremor axes."""
    deviation_deg: pd.DataFrame
    """Voluntary (< 2 Hz) deviation RMS, deg, worst tremor axis."""

    @property
    def seeds(self) -> list[int]:
        return [int(s) for s in self.suppression_pct.columns]

    @property
    def last_step(self) -> int:
        return int(self.suppression_pct.index.max())

    def median_suppression(self) -> pd.Series:
        """Median over seeds at the steps every seed logged."""
        return self.suppression_pct.dropna().median(axis=1)

    def median_deviation(self) -> pd.Series:
        return self.deviation_deg.dropna().median(axis=1)


def read_tsv_metric(path: Path) -> pd.Series:
    """One dvclive TSV (columns ``step`` and the metric) as a float series indexed by step."""
    try:
        frame = pd.read_csv(path, sep="\t")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise DataError(path, f"not a dvclive TSV: {exc}") from None
    if "step" not in frame.columns or len(frame.columns) != 2:
        raise DataError(path, f"expected columns 'step' and one metric, found {list(frame.columns)}")
    values = pd.to_numeric(frame.iloc[:, 1], errors="coerce")
    steps = pd.to_numeric(frame["step"], errors="coerce")
    if steps.isna().any():
        raise DataError(path, "non-numeric 'step' values")
    # a resumed run may log a step again: the latest row wins
    series = pd.Series(values.to_numpy(float), index=steps.astype(int).to_numpy(), name=path.stem)
    return series[~series.index.duplicated(keep="last")].sort_index()


def _seed_dirs(case_dir: Path) -> dict[int, Path]:
    found = {int(m.group(1)): p for p in case_dir.iterdir() if p.is_dir() and (m := _SEED_DIR.match(p.name))}
    return dict(sorted(found.items()))


def _axis_frame(seed_dir: Path, metric: str, axes: list[str]) -> pd.DataFrame:
    files = [seed_dir / "plots" / "metrics" / metric / f"{axis}.tsv" for axis in axes]
    for f in files:
        if not f.exists():
            raise DataError(f, f"missing: the training log has no {metric} curve for this tremor axis")
    return pd.concat([read_tsv_metric(f).rename(axis) for f, axis in zip(files, axes)], axis=1)


def read_case(live_dir: str | Path, case: str, axes: str | None = None) -> CaseCurves | None:
    """The training curves of ``case`` under ``live_dir`` (the train stage's ``--live``), or None when
    that case has no seed directories there, or no seed finished a training episode (a budget shorter
    than an episode logs no curve). ``axes``: the tremor axes the case stood for, joined by '-' (case
    auto: the patient's; None: the case itself)."""
    case_dir = Path(live_dir) / case
    seeds = _seed_dirs(case_dir) if case_dir.is_dir() else {}
    if not any((d / "plots" / "metrics" / SUPPRESSION_METRIC).is_dir() for d in seeds.values()):
        return None
    axes = (axes or case).split("-")
    suppression, deviation = {}, {}
    for seed, seed_dir in seeds.items():
        suppression[seed] = _axis_frame(seed_dir, SUPPRESSION_METRIC, axes).mean(axis=1, skipna=False)
        deviation[seed] = _axis_frame(seed_dir, DEVIATION_METRIC, axes).max(axis=1, skipna=False)
    return CaseCurves(case, pd.DataFrame(suppression).sort_index(), pd.DataFrame(deviation).sort_index())


def smoothed(curve: pd.Series, window: int = PLATEAU_WINDOW) -> pd.Series:
    """Centred running mean over ``window`` logged points (fewer at the ends)."""
    return curve.dropna().sort_index().rolling(window, center=True, min_periods=1).mean()


def plateau_step(curve: pd.Series, tolerance: float = PLATEAU_TOLERANCE_PCT, window: int = PLATEAU_WINDOW) -> int | None:
    """The first step of ``curve`` (indexed by step, higher is better) after which its centred running
    mean over ``window`` points never rises more than ``tolerance`` above its value at that step;
    None for an empty curve."""
    curve = curve.dropna().sort_index()
    if curve.empty:
        return None
    smooth = smoothed(curve, window).to_numpy()
    best_after = np.maximum.accumulate(smooth[::-1])[::-1]  # best value from each point on
    later_best = np.append(best_after[1:], -np.inf)
    first = int(np.flatnonzero(later_best - smooth <= tolerance)[0])
    return int(curve.index[first])


def _at(curve: pd.Series, step: int) -> float:
    """The curve's value at the last logged step not after ``step``."""
    before = curve[curve.index <= step]
    return float(before.iloc[-1]) if not before.empty else math.nan


def plateau_sentence(curves: CaseCurves, default_steps: int | None = None) -> str:
    """One line: where the median suppression stops improving, and the smoothed median figures there,
    at the default budget (when the run is longer) and at the end."""
    step = plateau_step(curves.median_suppression())
    sup, dev = smoothed(curves.median_suppression()), smoothed(curves.median_deviation())
    if step is None:
        return f"Case {curves.case}: no training episode was logged."
    points = [("the plateau", step), ("the end", curves.last_step)]
    if default_steps and curves.last_step > default_steps:
        points.insert(0, (f"the default budget ({default_steps:,} steps)", default_steps))
    figures = "; ".join(f"{_at(sup, s):.1f} % / {_at(dev, s):.2f}° at {name}" for name, s in sorted(points, key=lambda p: p[1]))
    return (f"Case {curves.case}: the median over {len(curves.seeds)} seed(s) stops improving at {step:,} environment "
            f"steps per seed (never more than {PLATEAU_TOLERANCE_PCT:g} percentage point higher afterwards): "
            f"{figures} (median over seeds, running mean of {PLATEAU_WINDOW} logged points, of the suppression / "
            "voluntary deviation of training episodes).")


def _suppression_view(median: pd.Series) -> tuple[float, float] | None:
    """A y range on the median's last 90 % (early, near-random policies amplify tremor by 100s of %,
    which would flatten the part where the plateau is decided)."""
    tail = median.iloc[len(median) // 10:].dropna()
    if tail.empty:
        return None
    low, high = np.percentile(tail.to_numpy(), [5, 100])
    return max(-100.0, float(low) - 5.0), min(105.0, float(high) + 3.0)


def figure_training_curves(curves: CaseCurves, path: str | Path, default_steps: int | None = None) -> None:
    """Suppression and voluntary deviation against environment steps: each seed thin, the median over
    seeds thick and its running mean, the plateau step dotted, the default budget dashed when the run
    is longer. The suppression axis shows the median's last 90 % (the first steps lie below it)."""
    fig, (ax_s, ax_d) = plt.subplots(2, 1, figsize=(9.5, 5.5), sharex=True)
    panels = ((ax_s, curves.suppression_pct, curves.median_suppression(),
               "tremor-band power removed, %\n(mean over tremor axes)"),
              (ax_d, curves.deviation_deg, curves.median_deviation(), "voluntary deviation RMS, °\n(worst tremor axis)"))
    for ax, per_seed, median, label in panels:
        for seed in per_seed.columns:
            s = per_seed[seed].dropna()
            ax.plot(s.index, s.to_numpy(), lw=0.7, alpha=0.6, label=f"seed {seed}")
        ax.plot(median.index, median.to_numpy(), color="black", lw=1.8, label="median over seeds")
        mean = smoothed(median)
        ax.plot(mean.index, mean.to_numpy(), color="tab:red", lw=1.0,
                label=f"median, running mean of {PLATEAU_WINDOW}")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    view = _suppression_view(curves.median_suppression())
    if view is not None:
        ax_s.set_ylim(*view)
    dev_median = curves.median_deviation()
    if dev_median.notna().any():
        ax_d.set_ylim(0.0, 2.0 * float(np.nanmax(dev_median.iloc[len(dev_median) // 10:])) + 0.1)
    step = plateau_step(curves.median_suppression())
    for ax in (ax_s, ax_d):
        if step is not None:
            ax.axvline(step, color="tab:red", ls=":", lw=1.0, label=f"median stops improving ({step:,})")
        if default_steps and curves.last_step > default_steps:
            ax.axvline(default_steps, color="tab:gray", ls="--", lw=1.0, label=f"default budget ({default_steps:,})")
    ax_s.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_s.set_title(f"Training curves, case {curves.case} (training episodes, dvclive)", fontsize=10)
    ax_d.set_xlabel("environment steps per seed")
    ax_d.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def training_section(live_dir: str | Path, cases: list[str], out_dir: str | Path, default_steps: int | None = None,
                     case_axes: dict[str, str] | None = None) -> str:
    """The report's Markdown section on the training curves of every case logged under ``live_dir``,
    its figures written to ``out_dir/training_curves_<case>.png``; "" when no case was logged.
    ``case_axes``: case → the tremor axes it stood for, where they differ (case auto)."""
    lines = []
    for case in cases:
        curves = read_case(live_dir, case, (case_axes or {}).get(case))
        if curves is None:
            if (Path(live_dir) / case).is_dir() and _seed_dirs(Path(live_dir) / case):
                lines += [f"- Case {case}: no training episode ended within the budget, so no curve was logged.", ""]
            continue
        file = f"training_curves_{case}.png"
        figure_training_curves(curves, Path(out_dir) / file, default_steps)
        lines += [f"- {plateau_sentence(curves, default_steps)}", "", f"![training curves, case {case}]({file})", ""]
    if not lines:
        return ""
    head = ["## Training curves", "",
            "Each seed's training episodes (thin) and the median over seeds (thick), from the train stage's dvclive "
            "logs: tremor-band power removed (mean over the case's tremor axes) and voluntary deviation (worst tremor "
            "axis), each a median over the episodes that ended in a logging window, on the training ranges. "
            f"Where the median stops improving: the first logged step after which its running mean over "
            f"{PLATEAU_WINDOW} logged points never rises more than {PLATEAU_TOLERANCE_PCT:g} percentage point. "
            "The evaluated controller is TD7's policy checkpoint (the policy with the best minimum return over its "
            "assessment episodes so far), which can be older than the policy of the last training episodes.", ""]
    return "\n".join(head + lines)
