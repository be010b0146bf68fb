"""The evaluation report: Markdown tables beside the paper's figures, and PNG figures (matplotlib, Agg).

Inputs are what the evaluate stage wrote per case: ``evaluation/<case>/summary.json`` (distributions
per controller, IQM [95 % CI] over seeds × episodes, probabilities of improvement, each seed's
median), ``evaluation/<case>/episodes.csv`` (one row per controller × training seed × episode ×
recording) and ``plots/<case>/<controller>.csv`` (one episode's per-step series).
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
import pandas as pd  # noqa: E402
from rliable import plot_utils  # noqa: E402

from pipeline.arm import JOINTS  # noqa: E402
from pipeline.evaluate import stats as S  # noqa: E402

#: Endrei et al. 2025, the authors' published evaluation logs of all 15 cases (their repository's Evaluation_logs,
#: the final "EVALUATION METRICS" block; docs/model.md §7): their metrics, computed their way. The angle and
#: total-amplitude lines are printed as changes; a reduction is positive here.
PAPER_PUBLISHED: dict[str, dict[str, Any]] = {
    "SFE": {"torque_reduced_pct": 79.1, "hand_reduced_pct": 11.5, "hand_mean_reduction_pct": 32.8, "angle": {"SFE": 24.3}},
    "SAA": {"torque_reduced_pct": 57.0, "hand_reduced_pct": 19.5, "hand_mean_reduction_pct": 31.7, "angle": {"SAA": 33.1}},
    "SEIR": {"torque_reduced_pct": 83.3, "hand_reduced_pct": 9.6, "hand_mean_reduction_pct": 34.6, "angle": {"SEIR": 28.8}},
    "EFE": {"torque_reduced_pct": 99.5, "hand_reduced_pct": 65.4, "hand_mean_reduction_pct": 80.1, "angle": {"EFE": 74.2}},
    "SFE-SAA": {"torque_reduced_pct": 84.0, "hand_reduced_pct": 40.9, "hand_mean_reduction_pct": 40.8,
                "angle": {"SFE": 25.2, "SAA": 31.8}},
    "SFE-SEIR": {"torque_reduced_pct": 83.0, "hand_reduced_pct": 15.8, "hand_mean_reduction_pct": 36.8,
                 "angle": {"SFE": 28.6, "SEIR": 12.0}},
    "SFE-EFE": {"torque_reduced_pct": 99.6, "hand_reduced_pct": 58.4, "hand_mean_reduction_pct": 57.4,
                "angle": {"SFE": 46.8, "EFE": 72.1}},
    "SAA-SEIR": {"torque_reduced_pct": 87.2, "hand_reduced_pct": 1.7, "hand_mean_reduction_pct": 30.2,
                 "angle": {"SAA": 28.1, "SEIR": 26.4}},
    "SAA-EFE": {"torque_reduced_pct": 99.4, "hand_reduced_pct": 88.1, "hand_mean_reduction_pct": 58.5,
                "angle": {"SAA": 33.5, "EFE": 80.3}},
    "SEIR-EFE": {"torque_reduced_pct": 99.5, "hand_reduced_pct": 49.1, "hand_mean_reduction_pct": 50.5,
                 "angle": {"SEIR": 17.1, "EFE": 66.7}},
    "SFE-SAA-SEIR": {"torque_reduced_pct": 82.7, "hand_reduced_pct": 16.5, "hand_mean_reduction_pct": 38.1,
                     "angle": {"SFE": 33.7, "SAA": 4.1, "SEIR": 3.1}},
    "SFE-SAA-EFE": {"torque_reduced_pct": 99.4, "hand_reduced_pct": 87.8, "hand_mean_reduction_pct": 55.2,
                    "angle": {"SFE": 16.5, "SAA": 32.2, "EFE": 55.3}},
    "SFE-SEIR-EFE": {"torque_reduced_pct": 99.4, "hand_reduced_pct": 51.4, "hand_mean_reduction_pct": 46.3,
                     "angle": {"SFE": 30.3, "SEIR": 8.2, "EFE": 55.6}},
    "SAA-SEIR-EFE": {"torque_reduced_pct": 99.2, "hand_reduced_pct": 65.6, "hand_mean_reduction_pct": 62.4,
                     "angle": {"SAA": 30.5, "SEIR": 26.0, "EFE": 64.7}},
    "SFE-SAA-SEIR-EFE": {"torque_reduced_pct": 98.8, "hand_reduced_pct": 59.4, "hand_mean_reduction_pct": 47.5,
                         "angle": {"SFE": 15.5, "SAA": 14.2, "SEIR": 13.9, "EFE": 45.6}},
}

CONTROLLER_LABEL = {"td7": "TD7 (ours)", "none": "no exoskeleton", "oracle": "oracle (privileged)",
                    "classical": "classical (DOB + AR predictor)", "td7_generic": "TD7 trained on generic tremor",
                    "predictive": "predictive (AR predictor, paper obs.)"}
COLOURS = {"td7": "tab:blue", "none": "tab:gray", "oracle": "tab:green", "classical": "tab:orange",
           "td7_generic": "tab:cyan", "predictive": "tab:purple"}


def _fmt(x: float | None, digits: int = 1) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _dist(d: Mapping[str, Any] | None, digits: int = 1) -> str:
    """'median [q1, q3] (worst 5 %: w)'."""
    if not d or not d.get("n"):
        return "–"
    return f"{_fmt(d['median'], digits)} [{_fmt(d['q1'], digits)}, {_fmt(d['q3'], digits)}] ({_fmt(d['worst5'], digits)})"


def tremor_joints(case: str) -> list[str]:
    return case.split("-")


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------
def honest_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """Cases × controllers × the honest metrics, distributions over episodes."""
    head = ("| case | controller | tremor-band power reduction % per axis | dB | hand tremor RMS reduction % "
            "| voluntary deviation ° (worst joint) | off-axis torque N·m (mean) | force N (mean / peak) | jerk N "
            "| diverged % |")
    lines = [head, "|" + " --- |" * 10]
    for case, m in metrics.items():
        for ctrl, c in m["controllers"].items():
            axes = tremor_joints(case)
            pct = "; ".join(f"{j} {_dist(c.get(f'power_reduction_pct_{j}'))}" for j in axes)
            db = "; ".join(f"{j} {_fmt(c.get(f'power_change_db_{j}', {}).get('median'))}" for j in axes)
            force = f"{_fmt(c['force_mean_n']['median'])} / {_fmt(c['force_peak_n']['median'])}"
            lines.append(f"| {case} | {CONTROLLER_LABEL.get(ctrl, ctrl)} | {pct} | {db} | {_dist(c['hand_tremor_reduction_pct'])} "
                         f"| {_dist(c['voluntary_deviation_deg'], 2)} | {_dist(c['off_axis_torque_mean_nm'], 2)} "
                         f"| {force} | {_fmt(c['force_jerk_n']['median'], 2)} | {_fmt(c.get('diverged_pct'))} |")
    return "\n".join(lines)


def paper_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """The paper's own metrics, computed their way for every controller, beside the published values."""
    lines = ["| case | source | torque reduced (% steps, any axis) | hand displacement reduced (% steps) "
             "| mean reduction in those steps % | per-joint angle reduction % |", "|" + " --- |" * 6]
    for case, m in metrics.items():
        pub = PAPER_PUBLISHED.get(case)
        if pub:
            angles = ", ".join(f"{j} {v}" for j, v in pub["angle"].items())
            lines.append(f"| {case} | **Endrei et al. 2025 (published)** | {pub['torque_reduced_pct']} | {pub['hand_reduced_pct']} "
                         f"| {pub['hand_mean_reduction_pct']} | {angles} |")
        for ctrl, c in m["controllers"].items():
            if ctrl == "none":
                continue
            p = c["paper"]
            angles = ", ".join(f"{j} {_fmt(p.get(f'angle_reduction_pct_{j}'))}" for j in tremor_joints(case))
            lines.append(f"| {case} | {CONTROLLER_LABEL.get(ctrl, ctrl)}, the paper's way "
                         f"| {_fmt(p.get('torque_reduced_pct'))} | {_fmt(p.get('hand_reduced_pct'))} "
                         f"| {_fmt(p.get('hand_mean_reduction_pct'))} | {angles} |")
    return "\n".join(lines)


def _ci(d: Mapping[str, Any] | None, digits: int = 1) -> str:
    """'IQM [low, high]'."""
    if not d or not d.get("n") or d.get("iqm") is None:
        return "–"
    return f"{_fmt(d['iqm'], digits)} [{_fmt(d['ci_low'], digits)}, {_fmt(d['ci_high'], digits)}]"


def headline_table(metrics: Mapping[str, Mapping[str, Any]], layout: str = "?") -> str:
    """Per case and controller, on actuator layout ``layout``: IQM [95 % CI] over seeds × episodes of the
    tremor-band power removed on each tremor axis and of the worst-joint voluntary deviation, the
    spread of TD7's seed medians; the TD7 row of the EFE case checked against the project's target
    (≥ 70 % with ≤ 1°, IQMs)."""
    lines = ["| case | layout | controller | tremor-band power removed, % IQM [95 % CI] | voluntary deviation °, IQM "
             "[95 % CI] | seed medians (power % / deviation °) | target ≥ 70 % and ≤ 1° |", "|" + " --- |" * 7]
    for case, m in metrics.items():
        st = m["statistics"]
        for ctrl, block in st["iqm"].items():
            power = "; ".join(f"{j} {_ci(block.get(f'power_reduction_pct_{j}'))}" for j in tremor_joints(case))
            vol = block["voluntary_deviation_deg"]
            seeds = "–"
            if ctrl == "td7" and st.get("seed_medians"):
                p_med = st["seed_medians"].get("power_reduction_pct", {})
                v_med = st["seed_medians"].get("voluntary_deviation_deg", {})
                seeds = ", ".join(f"s{s} {_fmt(p_med.get(s))} / {_fmt(v_med.get(s), 2)}" for s in p_med)
            target = "–"
            if case == "EFE" and ctrl == "td7":
                p, v = block.get("power_reduction_pct_EFE", {}).get("iqm"), vol.get("iqm")
                met = p is not None and v is not None and math.isfinite(p) and math.isfinite(v) and p >= 70 and v <= 1
                target = "**met**" if met else "**not met**"
            lines.append(f"| {case} | {layout} | {CONTROLLER_LABEL.get(ctrl, ctrl)} | {power} | {_ci(vol, 2)} | {seeds} "
                         f"| {target} |")
    return "\n".join(lines)


def improvement_table(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    """Per case: the probability that TD7 does better than each baseline on a random paired episode
    (power removed: higher; voluntary deviation: lower), with 95 % CIs."""
    lines = ["| case | comparison | P(more tremor-band power removed) [95 % CI] | P(less voluntary deviation) [95 % CI] |",
             "|" + " --- |" * 4]
    for case, m in metrics.items():
        for name, block in m["statistics"].get("improvement", {}).items():
            cells = []
            for col in ("power_reduction_pct", "voluntary_deviation_deg"):
                d = block.get(col) or {}
                cells.append("–" if d.get("p") is None else
                             f"{_fmt(d['p'], 2)} [{_fmt(d['ci_low'], 2)}, {_fmt(d['ci_high'], 2)}]")
            baseline = name.removeprefix("td7_over_")
            lines.append(f"| {case} | TD7 over {CONTROLLER_LABEL.get(baseline, baseline)} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------
FLOOR_PCT = -100.0  # power "reductions" below this (amplification > 2×) are drawn at the floor and counted


def _floor(ax: plt.Axes, positions: Sequence[float], data: Sequence[np.ndarray]) -> None:
    """Keep the axis readable when a controller amplifies tremor: clip the view at FLOOR_PCT and write
    how many episodes lie below it under each box."""
    low = [int(np.sum(d < FLOOR_PCT)) for d in data]
    if not any(low):
        return
    ax.set_ylim(FLOOR_PCT - 15.0, 105.0)
    for x, n in zip(positions, low):
        if n:
            ax.annotate(f"{n}↓", (x, FLOOR_PCT - 8.0), ha="center", fontsize=6, color="tab:red")
    ax.axhline(FLOOR_PCT, color="tab:red", lw=0.5, ls=":")


def _box(ax: plt.Axes, data: Sequence[np.ndarray], labels: Sequence[str], colours: Sequence[str]) -> None:
    data = [d[np.isfinite(d)] if d.size else np.array([np.nan]) for d in data]
    parts = ax.boxplot([d if d.size else [np.nan] for d in data], patch_artist=True, showfliers=True,
                       widths=0.6, medianprops={"color": "black"})
    for patch, colour in zip(parts["boxes"], colours):
        patch.set_facecolor(colour)
        patch.set_alpha(0.6)
    ax.set_xticks(range(1, len(labels) + 1), labels, rotation=45, ha="right", fontsize=8)
    _floor(ax, range(1, len(labels) + 1), data)


def figure_suppression_per_case(episodes: pd.DataFrame, path: Path, controllers: Sequence[str]) -> None:
    """Fig. 4 analogue: tremor-band power reduction (mean over tremor axes) per case, box per controller."""
    cases = list(dict.fromkeys(episodes["case"]))
    ctrls = [c for c in controllers if c != "none" and c in set(episodes["controller"])]
    fig, ax = plt.subplots(figsize=(min(16.0, max(7.0, 3.0 + 0.4 * len(cases) * max(1, len(ctrls)))), 4.5))
    width = 0.8 / max(1, len(ctrls))
    clipped = []
    for k, ctrl in enumerate(ctrls):
        data = [episodes.loc[(episodes["case"] == case) & (episodes["controller"] == ctrl), "power_reduction_pct"]
                .to_numpy(float) for case in cases]
        data = [d[np.isfinite(d)] for d in data]
        pos = np.arange(len(cases)) + (k - (len(ctrls) - 1) / 2) * width
        parts = ax.boxplot([d if d.size else [np.nan] for d in data], positions=pos, widths=width * 0.9,
                           patch_artist=True, showfliers=False, medianprops={"color": "black"})
        for patch in parts["boxes"]:
            patch.set_facecolor(COLOURS.get(ctrl, "tab:purple"))
            patch.set_alpha(0.6)
        clipped.append((pos, data))
        ax.plot([], [], "s", color=COLOURS.get(ctrl, "tab:purple"), label=CONTROLLER_LABEL.get(ctrl, ctrl))
        if "train_seed" in episodes and episodes.loc[episodes["controller"] == ctrl, "train_seed"].notna().any():
            _seed_medians(ax, episodes, cases, ctrl, pos)
    ax.set_xticks(range(len(cases)), cases, rotation=45, ha="right", fontsize=8)
    for pos, data in clipped:
        _floor(ax, pos, data)
    ax.axhline(0.0, color="black", lw=0.5)
    ax.set_ylabel("tremor-band power removed, %\n(mean over tremor axes)")
    ax.set_title("Tremor suppression per case (test ranges, paired episodes)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _seed_medians(ax: plt.Axes, episodes: pd.DataFrame, cases: Sequence[str], ctrl: str, positions: np.ndarray) -> None:
    """Each training seed's median power reduction as a dot beside the controller's box."""
    rows = episodes[episodes["controller"] == ctrl]
    for x, case in zip(positions, cases):
        medians = rows[rows["case"] == case].groupby("train_seed")["power_reduction_pct"].median().to_numpy(float)
        medians = medians[np.isfinite(medians)]
        ax.scatter(np.full(medians.size, x), np.clip(medians, FLOOR_PCT, None), s=14, edgecolors="black", zorder=3,
                   marker="o", facecolors="white", linewidths=0.8)
    ax.scatter([], [], s=14, edgecolors="black", marker="o", facecolors="white",
               label=f"{CONTROLLER_LABEL.get(ctrl, ctrl)}: seed medians")


def figure_performance_profile(episodes: pd.DataFrame, path: Path, controllers: Sequence[str], reps: int = 2000,
                               seed: int = 0) -> None:
    """rliable's performance profile: the fraction of runs (seed × episode × recording, every case)
    whose tremor-band power removed exceeds τ, with 95 % stratified-bootstrap bands (strata: case ×
    recording)."""
    taus = np.linspace(0.0, 100.0, 101)
    strata_key = (episodes["case"] + "/" + episodes["recording"]).to_numpy()
    profiles, bands = {}, {}
    ctrls = [c for c in controllers if c in set(episodes["controller"])]
    for k, ctrl in enumerate(ctrls):
        rows = episodes["controller"].to_numpy() == ctrl
        strata = S.by_stratum(episodes["power_reduction_pct"].to_numpy(float)[rows], strata_key[rows])
        label = CONTROLLER_LABEL.get(ctrl, ctrl)
        profiles[label], bands[label] = S.performance_profile(strata, taus, reps, S.rng_for(seed, 200 + k))
    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=bands, ax=ax,
                                         colors={CONTROLLER_LABEL.get(c, c): COLOURS.get(c, "tab:purple") for c in ctrls},
                                         xlabel=r"tremor-band power removed $\tau$, %",
                                         ylabel=r"fraction of runs with power removed $> \tau$",
                                         labelsize="medium", ticklabelsize="medium")
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("Performance profile (runs: seed × episode × recording; 95 % bootstrap bands)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_per_movement(episodes: pd.DataFrame, case: str, path: Path, controllers: Sequence[str]) -> None:
    """Fig. 5 analogue: power reduction per reference movement for one case."""
    ep = episodes[episodes["case"] == case]
    movements = sorted(set(ep["movement"]))
    ctrls = [c for c in controllers if c != "none" and c in set(ep["controller"])]
    fig, axes = plt.subplots(1, max(1, len(ctrls)), figsize=(3.2 * max(1, len(ctrls)) + 1, 3.8), sharey=True, squeeze=False)
    for ax, ctrl in zip(axes[0], ctrls):
        data = [ep.loc[(ep["controller"] == ctrl) & (ep["movement"] == m), "power_reduction_pct"].to_numpy(float)
                for m in movements]
        _box(ax, data, movements, [COLOURS.get(ctrl, "tab:purple")] * len(movements))
        ax.axhline(0.0, color="black", lw=0.5)
        ax.set_title(CONTROLLER_LABEL.get(ctrl, ctrl), fontsize=9)
    axes[0][0].set_ylabel("tremor-band power reduction, %")
    fig.suptitle(f"Suppression per movement, case {case}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_trajectory(series: Mapping[str, pd.DataFrame], case: str, path: Path, controller: str = "td7") -> None:
    """Fig. 6 analogue: (A) a tremor-axis angle with and without the exoskeleton against the
    reference; (B–D) exoskeleton torque on joints without tremor; (E) torque on a tremor joint:
    the tremor's and what is left with the exoskeleton."""
    s = series.get(controller)
    if s is None:
        s = next(iter(series.values()))
        controller = next(iter(series))
    axes_t = tremor_joints(case)
    j = axes_t[0]
    others = [o for o in ("SFE", "SAA", "SEIR", "EFE", "FPS") if o not in axes_t][:3]
    fig, axs = plt.subplots(2 + math.ceil(len(others) / 3), 1, figsize=(7.5, 8.0), sharex=True)
    t = s["t_s"].to_numpy()
    ax = axs[0]
    ax.plot(t, s[f"{j}_ref_deg"], color="black", lw=1.2, label="reference")
    ax.plot(t, s[f"{j}_free_deg"], color=COLOURS["none"], lw=0.8, label="tremor, no exoskeleton")
    ax.plot(t, s[f"{j}_deg"], color=COLOURS.get(controller, "tab:blue"), lw=0.8,
            label=f"tremor, {CONTROLLER_LABEL.get(controller, controller)}")
    ax.set_ylabel(f"{j} angle, °")
    ax.set_title(f"(A) trajectory, case {case}, {s['recording'].iloc[0]}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax = axs[1]
    for k, o in enumerate(others):
        ax.plot(t, s[f"exo_torque_{o}_nm"], lw=0.8, label=o)
    ax.set_ylabel("exo torque, N·m")
    ax.set_title("(B–D) exoskeleton torque on joints without tremor", fontsize=9)
    ax.legend(fontsize=7, loc="upper right", ncol=3)
    ax = axs[-1]
    ax.plot(t, s[f"tremor_torque_{j}_nm"], color=COLOURS["none"], lw=0.8, label="tremor torque")
    ax.plot(t, s[f"tremor_torque_{j}_nm"] + s[f"exo_torque_{j}_nm"], color=COLOURS.get(controller, "tab:blue"),
            lw=0.8, label="tremor + exoskeleton torque")
    ax.set_ylabel(f"{j} torque, N·m")
    ax.set_xlabel("time, s")
    ax.set_title(f"(E) torque on the tremor joint {j}", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# The document
# --------------------------------------------------------------------------------------------
def headline_sentence(case: str, m: Mapping[str, Any]) -> str:
    """One sentence per case: each controller's IQM [95 % CI] power removed on the case's tremor axes
    (their mean) and voluntary deviation."""
    iqm = m["statistics"]["iqm"]
    parts = []
    for ctrl, st in iqm.items():
        if ctrl == "none":
            continue
        parts.append(f"{CONTROLLER_LABEL.get(ctrl, ctrl)} removes {_ci(st['power_reduction_pct'])} % of the tremor-band "
                     f"power with a voluntary-motion deviation of {_ci(st['voluntary_deviation_deg'], 2)}° (worst joint)")
    none = iqm.get("none")
    tail = (f"; without the exoskeleton the deviation below 2 Hz is {_ci(none['voluntary_deviation_deg'], 2)}°"
            if none else "")
    return f"Case {case} (IQM [95 % CI] over seeds × episodes): " + "; ".join(parts) + tail + "."


def markdown(metrics: Mapping[str, Mapping[str, Any]], figures: Sequence[tuple[str, str]], gif: str | None,
             configuration: Sequence[str] = (), layout: str = "?") -> str:
    """The report: ``configuration`` (``provenance.markdown_lines``) as its header, then the headline
    on actuator layout ``layout``, the statistics across seeds, the tables and the figures."""
    first = next(iter(metrics.values()))
    seeds = first.get("train_seeds") or []
    lines = [
        "# Evaluation report",
        "",
        *configuration,
        f"Randomisation ranges: **{first.get('ranges', 'test')}** (out of the training distribution, docs/model.md §4); "
        f"{first.get('episodes_per_recording')} episode(s) × {len(first.get('recordings', []))} reference recording(s) "
        "per case and controller, the same seeds for every controller (paired: the same tremor, anatomy and "
        "actuator draws). Metric definitions: `docs/metrics.md`.",
        "",
        "## Headline",
        "",
        f"TD7 trained with {len(seeds)} seed(s) {list(seeds)}; every seed's controller and every baseline ran the same "
        "paired episodes. IQM: the interquartile mean over seeds × episodes × recordings; 95 % CI: stratified "
        f"bootstrap ({first['statistics']['bootstrap_reps']} replicates; strata: reference recordings; a baseline's "
        "interval covers the episodes only, it has no training seed). Definitions: `docs/metrics.md`.",
        "",
    ]
    lines += [headline_table(metrics, layout), ""]
    lines += [f"- {headline_sentence(case, m)}" for case, m in metrics.items()]
    lines += ["", "### Probability of improvement", "",
              "P(TD7 does better than the baseline on a random episode of the same recording), averaged over the "
              "recordings; ties count one half.", "", improvement_table(metrics)]
    lines += ["", "## Honest metrics", "",
              "Per case and controller, median [q1, q3] (worst 5 %) over episodes (TD7: over seeds × episodes); dB "
              "and force columns are medians.",
              "", honest_table(metrics), "",
              "## The paper's metrics, computed the paper's way", "",
              "These count only the steps where something improved and drop every worsening (docs/model.md §8.7), so "
              "they cannot show interference with voluntary motion; they are here only to stand beside the "
              "published numbers.", "", paper_table(metrics), "", "## Figures", ""]
    for title, file in figures:
        lines += [f"### {title}", "", f"![{title}]({file})", ""]
    if gif:
        lines += ["### Animation", "", f"![arm and cables]({gif})", ""]
    return "\n".join(lines)
