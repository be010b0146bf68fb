"""The study's part of the report: one table row per case and controller, the targets, the figures.

Inputs are ``pipeline.study.collect.Variant`` objects, one per observation mode. The baselines
(oracle, classical, predictive where evaluated, no exoskeleton) do not depend on the trained
controller's observation mode and meet the same paired episodes in every variant, so they are
shown once, from the first variant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.evaluate import report as R  # noqa: E402
from pipeline.study.collect import Variant, study_variants, sweep_variants  # noqa: E402
from pipeline.study.config import StudyConfig  # noqa: E402

BASELINES = ("oracle", "classical", "predictive")  # those evaluated are shown
#: TD7 with the paper's observation removes at least this share of the oracle's reduction (single axis).
ORACLE_SHARE = 0.9
MAX_DEVIATION_DEG = 1.0  # EFE's voluntary deviation, °
#: TD7 with the sensor observation beats classical on the paired episodes with at least this probability.
P_OVER_CLASSICAL = 0.6


def _iqm(summary: Mapping[str, Any], ctrl: str, metric: str) -> float | None:
    v = summary["statistics"]["iqm"].get(ctrl, {}).get(metric, {}).get("iqm")
    return None if v is None or not math.isfinite(v) else float(v)


def rows(variants: Mapping[str, Variant]) -> list[tuple[str, str, str, Mapping[str, Any]]]:
    """(case, label, controller, summary) for every table row: TD7 of each variant, then the baselines."""
    first = next(iter(variants.values()))
    out = []
    for case in first.metrics:
        for obs, v in variants.items():
            if case in v.metrics and "td7" in v.metrics[case]["statistics"]["iqm"]:
                out.append((case, f"TD7, {obs} observation", "td7", v.metrics[case]))
        for ctrl in BASELINES:
            if ctrl in first.metrics[case]["statistics"]["iqm"]:
                out.append((case, R.CONTROLLER_LABEL.get(ctrl, ctrl), ctrl, first.metrics[case]))
    return out


def study_table(variants: Mapping[str, Variant]) -> str:
    """Per case and controller, IQM [95 % CI] over seeds × episodes: tremor-band power removed on
    each tremor axis, voluntary deviation (worst joint), hand tremor RMS reduction and mean force."""
    lines = ["| case | controller | tremor-band power removed per axis, % | voluntary deviation, ° "
             "| hand tremor reduced, % | mean force, N |", "|" + " --- |" * 6]
    for case, label, ctrl, summary in rows(variants):
        st = summary["statistics"]["iqm"][ctrl]
        power = "; ".join(f"{j} {R._ci(st.get(f'power_reduction_pct_{j}'))}" for j in case.split("-"))
        lines.append(f"| {case} | {label} | {power} | {R._ci(st.get('voluntary_deviation_deg'), 2)} "
                     f"| {R._ci(st.get('hand_tremor_reduction_pct'))} | {R._ci(st.get('force_mean_n'))} |")
    return "\n".join(lines)


def _p(summary: Mapping[str, Any], ctrl: str, over: str, metric: str = "power_reduction_pct") -> float | None:
    """P(ctrl > over) on ``metric`` over the paired episodes (None where not evaluated)."""
    v = summary["statistics"].get("improvement", {}).get(f"{ctrl}_over_{over}", {}).get(metric, {}).get("p")
    return None if v is None else float(v)


def target_checks(case: str, observation: str, summary: Mapping[str, Any]) -> dict[str, bool | None]:
    """The study's figures to reach for TD7 in one case and observation mode (None: not evaluated).

    Every case: no tremor axis amplified (the 95 % CI's lower bound of the power removed > 0 on each);
    EFE's voluntary deviation ≤ 1°. Sensor observation: P(TD7 > classical) ≥ 0.6 in power removed, with
    a voluntary deviation (IQM) no larger than classical's. Paper observation: power removed (IQM) ≥
    classical's, and on a single axis ≥ 90 % of the oracle's."""
    iqm = summary["statistics"]["iqm"]
    red, dev = _iqm(summary, "td7", "power_reduction_pct"), _iqm(summary, "td7", "voluntary_deviation_deg")

    def ge(a: float | None, b: float | None) -> bool | None:
        return None if a is None or b is None else a >= b

    axes = case.split("-")
    lows = [(iqm.get("td7", {}).get(f"power_reduction_pct_{j}") or {}).get("ci_low") for j in axes]
    checks: dict[str, bool | None] = {"nothing amplified": None if None in lows else all(lo > 0 for lo in lows)}
    if case == "EFE":
        checks[f"≤ {MAX_DEVIATION_DEG:g}°"] = None if dev is None else dev <= MAX_DEVIATION_DEG
    if observation == "sensor":
        p = _p(summary, "td7", "classical")
        checks[f"P(> classical) ≥ {P_OVER_CLASSICAL:g}"] = None if p is None else p >= P_OVER_CLASSICAL
        checks["deviation ≤ classical"] = ge(_iqm(summary, "classical", "voluntary_deviation_deg"), dev)
    else:
        checks["≥ classical"] = ge(red, _iqm(summary, "classical", "power_reduction_pct"))
        if len(axes) == 1:
            oracle = _iqm(summary, "oracle", "power_reduction_pct")
            checks[f"≥ {ORACLE_SHARE:.0%} of oracle"] = ge(red, None if oracle is None else ORACLE_SHARE * oracle)
    return checks


def targets_table(variants: Mapping[str, Variant]) -> str:
    """One row per case and observation mode: TD7's figures beside the baselines', the probabilities that
    it does better than classical and than predictive (which sees the paper observation's privileged
    tremor torque) on a paired episode, each target met or not."""
    lines = ["| case | TD7 obs. | TD7 power %, deviation ° | oracle | classical | P(TD7 > classical) "
             "| P(TD7 > predictive) | targets |", "|" + " --- |" * 8]
    for obs, v in variants.items():
        for case, s in v.metrics.items():
            checks = target_checks(case, obs, s)
            marks = "; ".join(f"{k} {'**met**' if ok else '–' if ok is None else '**not met**'}" for k, ok in checks.items())
            lines.append(f"| {case} | {obs} | {_pair(s, 'td7')} | {_pair(s, 'oracle')} | {_pair(s, 'classical')} "
                         f"| {R._fmt(_p(s, 'td7', 'classical'), 2)} | {R._fmt(_p(s, 'td7', 'predictive'), 2)} | {marks} |")
    return "\n".join(lines)


def _pair(s: Mapping[str, Any], ctrl: str) -> str:
    return f"{R._fmt(_iqm(s, ctrl, 'power_reduction_pct'))} %, {R._fmt(_iqm(s, ctrl, 'voluntary_deviation_deg'), 2)}°"


def beyond_lines(variants: Mapping[str, Variant]) -> list[str]:
    """The same models beyond the test ranges (``sim.randomisation.beyond``): per case, TD7's and
    classical's power removed on the test ranges and beyond, each one's drop, and whether TD7's is
    no larger (the method degrades no faster than classical). Empty without that evaluation."""
    rows = [(obs, case, s, v.beyond.metrics[case]) for obs, v in variants.items() if v.beyond
            for case, s in v.metrics.items() if case in v.beyond.metrics]
    if not rows:
        return []
    lines = ["### Beyond the test ranges", "",
             "The same models on ranges wider than the test ranges (anatomy, cable precision and shift, both "
             "tremor frequencies and the amplitude: `sim.randomisation.beyond`, docs/model.md §4.3). Power "
             "removed, IQM %, test → beyond (drop); P(TD7 > classical) beyond.", "",
             "| case | TD7 obs. | TD7 | classical | P(TD7 > classical) | degrades no faster |", "|" + " --- |" * 6]
    for obs, case, test, beyond in rows:
        cells, drops = [], []
        for ctrl in ("td7", "classical"):
            a, b = _iqm(test, ctrl, "power_reduction_pct"), _iqm(beyond, ctrl, "power_reduction_pct")
            drops.append(None if a is None or b is None else a - b)
            cells.append(f"{R._fmt(a)} → {R._fmt(b)} ({R._fmt(drops[-1])})")
        ok = None if None in drops else drops[0] <= drops[1]
        lines.append(f"| {case} | {obs} | {cells[0]} | {cells[1]} | {R._fmt(_p(beyond, 'td7', 'classical'), 2)} "
                     f"| {'–' if ok is None else '**yes**' if ok else '**no**'} |")
    return [*lines, ""]


def figure_study(variants: Mapping[str, Variant], path: Path) -> None:
    """Fig. 4 analogue with intervals: per case, IQM and 95 % CI of the tremor-band power removed
    (mean over the case's tremor axes) of TD7 in every observation mode and of the baselines."""
    series = [(f"TD7, {obs} obs.", "td7", v) for obs, v in variants.items()]
    first = next(iter(variants.values()))
    shown_baselines = [c for c in BASELINES if any(c in m["statistics"]["iqm"] for m in first.metrics.values())]
    series += [(R.CONTROLLER_LABEL.get(c, c), c, first) for c in shown_baselines]
    cases = list(first.metrics)
    colours = ["tab:blue", "tab:cyan", "tab:olive"][: len(variants)] + [R.COLOURS[c] for c in shown_baselines]
    fig, ax = plt.subplots(figsize=(max(7.0, 0.75 * len(cases) + 3.0), 4.5))
    width = 0.8 / len(series)
    for k, ((label, ctrl, v), colour) in enumerate(zip(series, colours)):
        x = np.arange(len(cases)) + (k - (len(series) - 1) / 2) * width
        stats = [v.metrics.get(c, {}).get("statistics", {}).get("iqm", {}).get(ctrl, {}).get("power_reduction_pct") or {}
                 for c in cases]
        mid = np.array([s.get("iqm", np.nan) if s.get("iqm") is not None else np.nan for s in stats], float)
        lo = np.array([s.get("ci_low", np.nan) if s.get("ci_low") is not None else np.nan for s in stats], float)
        hi = np.array([s.get("ci_high", np.nan) if s.get("ci_high") is not None else np.nan for s in stats], float)
        shown = np.clip(mid, R.FLOOR_PCT, None)
        ax.errorbar(x, shown, yerr=[np.clip(shown - np.clip(lo, R.FLOOR_PCT, None), 0, None),
                                    np.clip(np.clip(hi, R.FLOOR_PCT, None) - shown, 0, None)],
                    fmt="o", ms=4, capsize=2, color=colour, label=label)
        below = mid < R.FLOOR_PCT
        if below.any():
            ax.scatter(x[below], np.full(below.sum(), R.FLOOR_PCT), marker="v", color=colour, zorder=3)
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_xticks(range(len(cases)), cases, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("tremor-band power removed, %\n(mean over tremor axes; IQM, 95 % CI)")
    ax.set_title(f"Tremor suppression per case, test ranges (▼: below {R.FLOOR_PCT:.0f} %)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def timing_lines(variants: Mapping[str, Variant]) -> list[str]:
    """Where the study's time went, per observation mode (from ``study.json``)."""
    out = []
    for obs, v in variants.items():
        if not v.timing:
            continue
        workers = "; ".join(f"{'+'.join(w['cases'])}: {w['members']} members, training {w['train_s'] / 60:.1f} min, "
                            f"evaluation {w['evaluate_s'] / 60:.1f} min" for w in v.timing["workers"])
        out.append(f"- {obs} observation: {v.timing['wall_s'] / 60:.1f} min wall in {len(v.timing['workers'])} "
                   f"process(es) ({workers}).")
    return out


def study_section(variants: Mapping[str, Variant], out_dir: Path, controllers: Sequence[str]) -> str:
    """The study's Markdown section; its figures are written into ``out_dir``."""
    figure_study(variants, out_dir / "study_suppression.png")
    box_figures = []
    for obs, v in variants.items():
        name = f"study_suppression_{obs}.png"
        R.figure_suppression_per_case(v.table, out_dir / name, controllers)
        box_figures.append((obs, name))
    first = next(iter(variants.values()))
    n_cases, seeds = len(first.metrics), next(iter(first.metrics.values())).get("train_seeds") or []
    lines = ["## The study: every tremor case, both observation modes", "",
             f"{n_cases} tremor case(s) × {len(seeds)} training seed(s) {list(seeds)} × observation mode(s) "
             f"{', '.join(variants)}; the baselines meet the same paired test episodes. IQM [95 % CI] over seeds × "
             "episodes (stratified bootstrap; strata: the reference recordings).", ""]
    timing = timing_lines(variants)
    if timing:
        lines += ["Time:", "", *timing, ""]
    lines += [study_table(variants), "", "### Figures to reach", "",
              "Every case: no tremor axis amplified (the 95 % CI's lower bound of the power removed above 0 on "
              f"each), and EFE's voluntary deviation ≤ {MAX_DEVIATION_DEG:g}°. Sensor observation: P(TD7 > classical) "
              f"≥ {P_OVER_CLASSICAL:g} in power removed on the paired episodes, with no more voluntary deviation (IQM) "
              "than classical. Paper observation: power removed (IQM) ≥ classical's, and on a single axis ≥ "
              f"{ORACLE_SHARE:.0%} of the oracle's.", "", targets_table(variants), "",
              *beyond_lines(variants),
              "![the study's suppression per case](study_suppression.png)", ""]
    for obs, name in box_figures:
        lines += [f"Distribution over seeds × episodes, TD7 with the {obs} observation (boxes: quartiles; dots: "
                  "seed medians):", "", f"![suppression per case, {obs} observation]({name})", ""]
    for obs, v in variants.items():
        lines += [f"### The paper's metrics, {obs} observation", "", R.paper_table(v.metrics), ""]
    return "\n".join(lines)


def report_section(study: StudyConfig, controllers: Sequence[str], root: Path, out_dir: Path,
                   sweep_dir: Path | None = None) -> str:
    """The study section of the report (empty when there is no study): from ``sweep_dir``'s jobs when
    given (``pipeline.study.collect.sweep_variants``), else from the DVC study's outputs below ``root``
    (``study.observations`` × ``study.cases``); ``controllers``: ``evaluate.controllers``."""
    if sweep_dir is not None:
        variants = sweep_variants(sweep_dir)
    else:
        if not study.observations:
            return ""
        variants = study_variants(root, study.observations, study.cases)
    return study_section(variants, out_dir, list(controllers))
