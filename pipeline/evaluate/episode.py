"""One evaluated episode's arrays, its scalar metrics, and their distribution over episodes."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from pipeline.arm import JOINTS
from pipeline.evaluate import metrics as M
from pipeline.evaluate import stats as S
from pipeline.evaluate.config import KNOWN_CONTROLLERS, EvaluateConfig
from pipeline.signal import band_power, power_reduction, voluntary_deviation_deg

ACTUATORS = tuple(f"a{i}" for i in range(1, 8))
#: Episodes shorter than this (steps) get no spectral metrics (a controller that diverged at once).
MIN_STEPS = 16


@dataclasses.dataclass
class Episode:
    """Per-step arrays of one controller on one reference recording, time along axis 0.

    Angles rad, torques N·m (about the joints of ``pipeline.arm.JOINTS``), forces N, positions m in
    the torso frame. ``*_free``: the twin run with zero exoskeleton force and the same tremor.
    """

    controller: str
    case: str
    episode: int  # index of the evaluation round (seed = cfg.seed + episode)
    recording: str
    movement: str
    dt: float  # s per step
    diverged: bool  # the environment ended it early: the deviation left the plausible range
    tremor_mask: np.ndarray  # [7] bool
    tremor_torque: np.ndarray  # [T, 7]
    exo_torque: np.ndarray  # [T, 7]
    deviation: np.ndarray  # [T, 7] q − q_ref
    deviation_free: np.ndarray  # [T, 7]
    q_ref: np.ndarray  # [T, 7]
    forces: np.ndarray  # [T, 7] delivered cable forces
    hand_pos: np.ndarray  # [T, 3]
    hand_pos_free: np.ndarray  # [T, 3]
    hand_ref: np.ndarray  # [T, 3] hand position on the reference trajectory
    train_seed: int | None = None  # the trained controller's training seed; None for a baseline

    @property
    def steps(self) -> int:
        return int(self.deviation.shape[0])

    @property
    def tremor_joints(self) -> list[str]:
        return [j for j, m in zip(JOINTS, self.tremor_mask) if m]


#: Metric columns where a lower value is better (all others: higher is better).
LOWER_IS_BETTER_PREFIXES = ("voluntary_deviation", "off_axis_torque", "force_", "power_change_db", "hand_tremor_rms")


def lower_is_better(column: str) -> bool:
    return column.startswith(LOWER_IS_BETTER_PREFIXES)


def episode_metrics(ep: Episode, cfg: EvaluateConfig) -> dict[str, object]:
    """Flat dict of one episode's metrics (scalars; per-joint / per-actuator values as suffixed keys).

    Definitions and units: ``pipeline.signal``, ``pipeline.evaluate.metrics`` and docs/metrics.md.
    """
    fs = 1.0 / ep.dt
    band = tuple(cfg.tremor_band_hz)
    mask = np.asarray(ep.tremor_mask, dtype=bool)
    row: dict[str, object] = {"controller": ep.controller, "train_seed": ep.train_seed, "case": ep.case,
                              "episode": ep.episode, "recording": ep.recording, "movement": ep.movement,
                              "steps": ep.steps, "diverged": ep.diverged}
    if ep.steps < MIN_STEPS:  # diverged at once: nothing to measure; counted by ``diverged``
        return row

    p_ctrl = band_power(ep.deviation, fs, band, cfg.welch_segment)
    p_free = band_power(ep.deviation_free, fs, band, cfg.welch_segment)
    pct, db = power_reduction(p_ctrl, p_free)
    for j in np.flatnonzero(mask):
        row[f"power_reduction_pct_{JOINTS[j]}"] = float(pct[j])
        row[f"power_change_db_{JOINTS[j]}"] = float(db[j])
    row["power_reduction_pct"] = float(np.nanmean(pct[mask])) if mask.any() else float("nan")

    row["hand_tremor_reduction_pct"] = M.hand_tremor_reduction(ep.hand_pos, ep.hand_pos_free, fs, band)
    row["hand_tremor_rms_mm"] = M.hand_tremor_rms_mm(ep.hand_pos, fs, band)
    row["hand_tremor_rms_free_mm"] = M.hand_tremor_rms_mm(ep.hand_pos_free, fs, band)

    vol = voluntary_deviation_deg(ep.deviation, fs, cfg.voluntary_cutoff_hz)
    vol_free = voluntary_deviation_deg(ep.deviation_free, fs, cfg.voluntary_cutoff_hz)
    row["voluntary_deviation_deg"] = float(vol.max())
    row["voluntary_deviation_free_deg"] = float(vol_free.max())
    for j, name in enumerate(JOINTS):
        row[f"voluntary_deviation_deg_{name}"] = float(vol[j])

    off = M.off_axis_torque(ep.exo_torque, mask)
    row["off_axis_torque_mean_nm"] = off["mean"]
    row["off_axis_torque_peak_nm"] = off["peak"]

    eff = M.effort(ep.forces)
    row["force_mean_n"] = float(eff["mean"].mean())
    row["force_peak_n"] = float(eff["peak"].max())
    row["force_jerk_n"] = float(eff["jerk"].mean())
    for a, name in enumerate(ACTUATORS):
        row[f"force_mean_n_{name}"] = float(eff["mean"][a])
        row[f"force_peak_n_{name}"] = float(eff["peak"][a])
        row[f"force_jerk_n_{name}"] = float(eff["jerk"][a])

    paper = M.paper_metrics(ep.tremor_torque, ep.exo_torque, ep.deviation, ep.deviation_free,
                            ep.hand_pos, ep.hand_pos_free, ep.hand_ref, mask)
    row["paper_torque_reduced_pct"] = paper["torque_reduced_pct"]
    row["paper_hand_reduced_pct"] = paper["hand_reduced_pct"]
    row["paper_hand_mean_reduction_pct"] = paper["hand_mean_reduction_pct"]
    for j, value in zip(ep.tremor_joints, paper["joint_angle_reduction_pct"]):  # type: ignore[arg-type]
        row[f"paper_angle_reduction_pct_{j}"] = float(value)
    return row


#: Columns summarised as distributions in metrics/<case>.json (the rest stay in episodes.csv).
SUMMARY_PREFIXES = ("power_reduction_pct", "power_change_db", "hand_tremor", "voluntary_deviation_deg",
                    "voluntary_deviation_free_deg", "off_axis_torque", "force_mean_n", "force_peak_n",
                    "force_jerk_n", "paper_")


def summarise(rows: pd.DataFrame) -> dict[str, dict[str, object]]:
    """Per controller: each metric column's distribution over episodes (``metrics.distribution``).

    The paper's metrics are also given as their plain mean over episodes (``paper`` block), the way
    the paper reports them.
    """
    out: dict[str, dict[str, object]] = {}
    for controller, group in rows.groupby("controller", sort=False):
        block: dict[str, object] = {"episodes": int(len(group)),
                                    "diverged_pct": float(100.0 * group["diverged"].astype(bool).mean())}
        for col in group.columns:
            if not col.startswith(SUMMARY_PREFIXES) or col.startswith("paper_"):
                continue
            if "_n_a" in col:  # per-actuator effort: mean only, as a list below
                continue
            block[col] = M.distribution(group[col].to_numpy(float), higher_is_better=not lower_is_better(col))
        for kind in ("mean", "peak", "jerk"):
            cols = [f"force_{kind}_n_{a}" for a in ACTUATORS if f"force_{kind}_n_{a}" in group]
            block[f"force_{kind}_n_per_actuator"] = [float(group[c].mean()) for c in cols]
        block["paper"] = {col.removeprefix("paper_"): float(np.nanmean(group[col].to_numpy(float)))
                          for col in group.columns if col.startswith("paper_") and group[col].notna().any()}
        out[str(controller)] = block
    return out


def stat_metrics(case: str) -> list[str]:
    """Columns summarised as IQM [95 % CI] over seeds × episodes: power removed on each tremor axis and
    their mean, voluntary deviation (worst joint), hand tremor, off-axis torque and mean force."""
    return ([f"power_reduction_pct_{j}" for j in case.split("-")]
            + ["power_reduction_pct", "voluntary_deviation_deg", "hand_tremor_reduction_pct",
               "off_axis_torque_mean_nm", "force_mean_n"])


#: Metrics compared by the probability of improvement of TD7 over a baseline.
IMPROVEMENT_METRICS = ("power_reduction_pct", "voluntary_deviation_deg")
#: The baselines TD7 is compared with, where evaluated (td7_generic: TD7 trained on the generic tremor ranges;
#: predictive: the base of a residual TD7 with the paper observation, as classical is with the sensor one).
#: Appended ones keep the bootstrap generators of the others.
IMPROVEMENT_BASELINES = ("classical", "none", "td7_generic", "predictive")


def seed_statistics(rows: pd.DataFrame, case: str, reps: int, seed: int) -> dict[str, object]:
    """Statistics across training seeds × episodes (``pipeline.evaluate.stats``; docs/metrics.md).

    Strata are the reference recordings; a run is one (training seed, episode) pair of a trained
    controller, one episode of a baseline. Returns ``iqm`` (controller → metric → IQM and CI),
    ``improvement`` (``td7_over_<baseline>`` → metric → probability of improvement and CI; lower is
    better for the voluntary deviation) and ``seed_medians`` (metric → training seed → median, TD7;
    ``seed_medians_td7_generic`` the same for the generic-trained baseline where evaluated).
    The bootstrap generator of each figure is drawn from ``seed`` and the figure's position.
    """
    metrics = stat_metrics(case)

    def strata(group: pd.DataFrame, col: str, sign: float = 1.0) -> list[np.ndarray]:
        values = group[col].to_numpy(float) if col in group else np.full(len(group), np.nan)
        return S.by_stratum(sign * values, group["recording"].to_numpy())

    groups = {str(c): g for c, g in rows.groupby("controller", sort=False)}
    iqm = {}
    for name, group in groups.items():
        c_index = KNOWN_CONTROLLERS.index(name) if name in KNOWN_CONTROLLERS else len(KNOWN_CONTROLLERS)
        iqm[name] = {col: S.iqm(strata(group, col), reps, S.rng_for(seed, c_index, m)) for m, col in enumerate(metrics)}
        axes = case.split("-")
        if len(axes) == 1:  # the mean over one axis is that axis: one figure, one interval
            iqm[name]["power_reduction_pct"] = iqm[name][f"power_reduction_pct_{axes[0]}"]
    improvement = {}
    if "td7" in groups:
        for b, baseline in enumerate(IMPROVEMENT_BASELINES):
            if baseline not in groups:
                continue
            block = {}
            for m, col in enumerate(IMPROVEMENT_METRICS):
                sign = -1.0 if lower_is_better(col) else 1.0
                block[col] = S.probability_of_improvement(strata(groups["td7"], col, sign), strata(groups[baseline], col, sign),
                                                          reps, S.rng_for(seed, 100 + b, m))
            improvement[f"td7_over_{baseline}"] = block
    def medians(group: pd.DataFrame) -> dict[str, object]:
        seeds = group["train_seed"].to_numpy(float)
        return {col: S.seed_medians(group[col].to_numpy(float), seeds) for col in metrics if col in group}

    seed_medians = medians(groups["td7"]) if "td7" in groups else {}
    out = {"strata": "recording", "bootstrap_reps": int(reps), "confidence": S.CONFIDENCE,
           "iqm": iqm, "improvement": improvement, "seed_medians": seed_medians}
    if "td7_generic" in groups:  # the generic-trained baseline's seeds too
        out["seed_medians_td7_generic"] = medians(groups["td7_generic"])
    return out
