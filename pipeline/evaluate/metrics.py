"""Suppression, interference and effort metrics on one episode's arrays (pure numpy).

The estimators they build on (tremor-band power and its reduction, filters, RMS, the voluntary
deviation) are ``pipeline.signal``'s, shared with the training curves. Every function takes per-step arrays of one episode, time along axis 0, sampled at ``fs`` Hz
(40 Hz in the simulator). Angles in rad in, degrees out where stated; torques N·m; forces N;
positions m (torso frame). "Free" arrays are the episode's twin: the same arm, anatomy and tremor
run with zero exoskeleton force, so every comparison is paired sample by sample.

Two families:
  * honest metrics (spectral power, RMS, every step counted, worsening counted), and
  * ``paper_*``: the metrics of Endrei et al. 2025 computed their way (docs/model.md §7), labelled
    as such, only so our numbers can stand beside the published ones. They count only the steps
    where something improved and so cannot show interference (docs/model.md §8.7).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pipeline.signal import TREMOR_BAND_HZ, bandpass, rms

# --------------------------------------------------------------------------------------------
# Honest metrics
# --------------------------------------------------------------------------------------------
def hand_tremor_reduction(
    hand_pos: np.ndarray, hand_pos_free: np.ndarray, fs: float, band: Sequence[float] = TREMOR_BAND_HZ
) -> float:
    """Hand end-point tremor displacement RMS reduction, %.

    hand_pos, hand_pos_free: [T, 3] hand position (m, torso frame) with and without the exoskeleton.
    The tremor displacement is the band-passed (``band``) position, so the voluntary movement drops
    out without needing the reference; RMS is of its Euclidean norm.
    100·(1 − RMS_ctrl/RMS_free): an amplitude ratio (halving the displacement gives 50 %).
    """
    r_ctrl = rms(np.linalg.norm(bandpass(hand_pos, fs, band), axis=1))
    r_free = rms(np.linalg.norm(bandpass(hand_pos_free, fs, band), axis=1))
    return float(100.0 * (1.0 - r_ctrl / r_free)) if r_free > 0 else float("nan")


def hand_tremor_rms_mm(hand_pos: np.ndarray, fs: float, band: Sequence[float] = TREMOR_BAND_HZ) -> float:
    """RMS of the hand's tremor-band displacement norm, mm."""
    return float(1e3 * rms(np.linalg.norm(bandpass(hand_pos, fs, band), axis=1)))




def off_axis_torque(exo_torque: np.ndarray, tremor_mask: np.ndarray) -> dict[str, float]:
    """Exoskeleton torque on the joints without tremor, N·m.

    exo_torque: [T, J] torque the cables apply about each joint (N·m); tremor_mask: [J] bool.
    ``mean``: mean over steps of Σ_j |τ_j| over non-tremor joints; ``peak``: max |τ_j| over steps
    and those joints; ``rms``: RMS over steps and those joints.
    """
    off = np.asarray(exo_torque, dtype=float)[:, ~np.asarray(tremor_mask, dtype=bool)]
    if off.shape[1] == 0:
        return {"mean": 0.0, "peak": 0.0, "rms": 0.0}
    a = np.abs(off)
    return {"mean": float(a.sum(axis=1).mean()), "peak": float(a.max()), "rms": float(rms(off.ravel()))}


def effort(forces: np.ndarray) -> dict[str, np.ndarray]:
    """Effort and smoothness per actuator from forces [T, A] in N.

    ``mean``, ``peak``: mean and maximum force (N); ``jerk``: RMS of the second difference
    F_t − 2F_{t−1} + F_{t−2} (N per step², at the control rate). Each [A].
    """
    f = np.asarray(forces, dtype=float)
    d2 = np.diff(f, n=2, axis=0) if f.shape[0] >= 3 else np.zeros((1, f.shape[1]))
    return {"mean": f.mean(axis=0), "peak": f.max(axis=0), "jerk": rms(d2)}


# --------------------------------------------------------------------------------------------
# The paper's metrics, computed the paper's way (docs/model.md §7) — labelled, not endorsed
# --------------------------------------------------------------------------------------------
def paper_torque_reduced_pct(tremor_torque: np.ndarray, exo_torque: np.ndarray, tremor_mask: np.ndarray) -> float:
    """PAPER: % of steps where the net torque |τ_tremor + τ_exo| is below |τ_tremor| on at least one
    tremor axis ("torque suppression" of Endrei et al.)."""
    m = np.asarray(tremor_mask, dtype=bool)
    tt = np.asarray(tremor_torque, dtype=float)[:, m]
    net = tt + np.asarray(exo_torque, dtype=float)[:, m]
    return float(100.0 * np.mean(np.any(np.abs(net) < np.abs(tt), axis=1)))


def paper_reduction(x: np.ndarray, x_free: np.ndarray) -> tuple[float, float]:
    """PAPER: per-step reduction r_t = 1 − |x_t|/|x_free,t| of a displacement magnitude.

    Returns (% of steps with r_t > 0, mean of r_t in % over only those steps) — worsening steps are
    dropped, as in the paper. NaN mean if no step improved. x, x_free: [T] magnitudes.
    """
    x = np.abs(np.asarray(x, dtype=float))
    x_free = np.abs(np.asarray(x_free, dtype=float))
    ok = x_free > 0
    r = np.where(ok, 1.0 - x / np.where(ok, x_free, 1.0), 0.0)
    better = ok & (r > 0)
    share = 100.0 * float(np.mean(better))
    mean = 100.0 * float(np.mean(r[better])) if better.any() else float("nan")
    return share, mean


def paper_metrics(
    tremor_torque: np.ndarray,
    exo_torque: np.ndarray,
    deviation: np.ndarray,
    deviation_free: np.ndarray,
    hand_pos: np.ndarray,
    hand_pos_free: np.ndarray,
    hand_ref: np.ndarray,
    tremor_mask: np.ndarray,
) -> dict[str, object]:
    """PAPER: the four figures of docs/model.md §7 for one episode.

    ``torque_reduced_pct``: % steps with torque reduced on any tremor axis; ``hand_reduced_pct``:
    % steps with the hand nearer the reference hand position than the free twin's hand;
    ``hand_mean_reduction_pct``: mean reduction of that distance over only those steps;
    ``joint_angle_reduction_pct``: per tremor joint, mean reduction of |deviation| over only the
    steps where it was reduced. hand_*: [T, 3] m; deviation*: [T, J] rad.
    """
    d = np.linalg.norm(np.asarray(hand_pos) - hand_ref, axis=1)
    d_free = np.linalg.norm(np.asarray(hand_pos_free) - hand_ref, axis=1)
    hand_share, hand_mean = paper_reduction(d, d_free)
    joints = np.flatnonzero(np.asarray(tremor_mask, dtype=bool))
    per_joint = [paper_reduction(deviation[:, j], deviation_free[:, j])[1] for j in joints]
    return {
        "torque_reduced_pct": paper_torque_reduced_pct(tremor_torque, exo_torque, tremor_mask),
        "hand_reduced_pct": hand_share,
        "hand_mean_reduction_pct": hand_mean,
        "joint_angle_reduction_pct": np.array(per_joint),
    }


# --------------------------------------------------------------------------------------------
# Distributions over episodes
# --------------------------------------------------------------------------------------------
def distribution(values: Sequence[float] | np.ndarray, higher_is_better: bool = True) -> dict[str, float]:
    """Median, quartiles, mean and the worst-5 % point of per-episode values (NaNs dropped).

    ``worst5`` is the 5th percentile when higher is better (95 % of episodes did at least this
    well), the 95th when lower is better. ``n`` counts the finite values.
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if v.size == 0:
        nan = float("nan")
        return {"median": nan, "q1": nan, "q3": nan, "mean": nan, "worst5": nan, "n": 0}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    worst = np.percentile(v, 5 if higher_is_better else 95)
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "mean": float(v.mean()),
            "worst5": float(worst), "n": int(v.size)}
