"""Orientation filter benchmark: BROAD accuracy (6-D and 9-D), leave-trials-out, and throughput.

    OMP_NUM_THREADS=1 python -m bench.fusion [--params params.yaml] [--broad ../shared/data/broad]
                                             [--seconds 600] [--no-loto] [--ablation]

BROAD (Laidig et al., Data 6(7), 2021, CC BY 4.0; read in place from ../shared, or from
``$TREMOR_EXO_SHARED/data/broad``): the benchmark's metric, error quaternion ``q_est ⊗ q_opt⁻¹`` in
the earth frame, RMS over ``movement == 1`` and finite ``opt_quat``, degrees. 6-D is judged on
inclination, 9-D on total error with the filter's output frame (ENU from the magnetometer's
initial heading) taken as is, no heading fitted.

Two figures per trial, both for one parameter set (``fusion`` of params.yaml, smoothed by default):
- fit: the parameters as they are, which were chosen on these same six trials;
- leave-trials-out: the trial with the parameters that the search below picks on the other five
  (every combination of ``SEARCH``'s values, the others as params.yaml says; the pick minimises the
  mean over those five of ``6-D inclination / 0.55 + 9-D total / 1.25``). Its mean estimates how
  the search's choice does on a trial it has not seen. The search's pick on all six should be the
  defaults: the line ``pick on all six`` says whether it is.
Targets for the smoothed output, leave-trials-out: mean 6-D inclination <= 0.55°, mean 9-D total
<= 1.25°. The causal filter's figures, and VQF's with its defaults (causal and offline, if the
``vqf`` package is installed; never used by the pipeline) stand beside. ``--ablation`` prints the
term-by-term comparison with VQF (docs/benchmarks.md): each of our terms switched to VQF's choice or
off, and VQF with each of its terms off. Throughput: samples per second for one sensor on one core
(wall clock and CPU time; the machine may be shared, so the CPU figure is the steadier one).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
import time
from pathlib import Path

import numpy as np

from pipeline.config import PARAMS_FILE, from_conf, load_typed
from pipeline.imu.ekf import FusionConfig
from pipeline.imu.fusion import fuse_recording, orientation_errors

SHARED = Path(os.environ.get("TREMOR_EXO_SHARED", Path(__file__).resolve().parents[1].parent / "shared"))
BROAD_DIR = SHARED / "data" / "broad"
TARGET_6D, TARGET_9D = 0.55, 1.25  # deg, mean over the trials, smoothed output

# The leave-trials-out search: the parameters that set how far gyro, bias and field are trusted
# against gravity (acc_noise is the scale the others are measured against).
SEARCH: dict[str, tuple[float, ...]] = {
    "gyro_noise": (0.0015, 0.003),
    "bias_walk": (2.0e-5, 6.0e-5, 2.0e-4),
    "mag_noise": (0.1, 0.2),
}

VQF_BIAS_WALK = math.radians(0.1) / math.sqrt(100.0)  # VQF's bias forgetting: (0.1 °/s)² per 100 s
VQF_REST_NOISE = 9 * math.radians(0.01)  # its rest measurement (biasSigmaRest 0.03 °/s), per √Hz
# Term by term: (label, our parameters changed from the defaults, VQF's changed from its own;
# None where the term has no counterpart on that side).
ABLATION: tuple[tuple[str, dict | None, dict | None], ...] = (
    ("defaults", {}, {}),
    ("rest detection off", {"rest_time": math.inf}, {"restBiasEstEnabled": False}),
    ("rest: tighter and shorter (0.3 m/s^2, 0.5 s)", {"rest_acc": 0.3, "rest_time": 0.5}, None),
    ("rest: VQF's measurement noise", {"rest_noise": VQF_REST_NOISE}, None),
    ("no bias estimation in motion", None, {"motionBiasEstEnabled": False}),
    ("no bias estimation", {"bias_walk": 1e-9, "bias_init_std": 1e-9, "rest_time": math.inf},
     {"motionBiasEstEnabled": False, "restBiasEstEnabled": False}),  # fmt: skip
    ("bias walk: VQF's forgetting", {"bias_walk": VQF_BIAS_WALK}, None),
    ("initial bias 1 sigma: VQF's 0.5 deg/s", {"bias_init_std": math.radians(0.5)}, None),
    ("acc low-pass 1.5 s", {"acc_lowpass_time": 1.5}, {"tauAcc": 1.5}),
    ("acc low-pass 6 s", {"acc_lowpass_time": 6.0}, {"tauAcc": 6.0}),
    ("mag: no disturbance rejection", {"mag_norm_gate": 10.0, "mag_dip_gate_deg": 90.0, "mag_innovation_gate_deg": 180.0},
     {"magDistRejectionEnabled": False}),  # fmt: skip
    ("mag: VQF's dip gate (10 deg)", {"mag_dip_gate_deg": 10.0}, None),
    ("mag: VQF's hold after a disturbance (0.5 s)", {"mag_undisturbed_time": 0.5}, None),
)


def load_trial(path: Path) -> dict[str, np.ndarray | float]:
    """One BROAD trial: acc, gyr, mag (sensor frame), opt_quat (wxyz, sensor → ENU), movement, rate."""
    from scipy.io import loadmat

    d = loadmat(path)
    return {
        "acc": d["imu_acc"], "gyr": d["imu_gyr"], "mag": d["imu_mag"], "opt_quat": d["opt_quat"],
        "movement": d["movement"].ravel().astype(bool), "rate": float(np.squeeze(d["sampling_rate"])),
    }  # fmt: skip


def score(q_est: np.ndarray, trial: dict) -> dict[str, float]:
    """RMS errors in degrees over movement phases with optical reference."""
    q_opt = trial["opt_quat"]
    mask = trial["movement"] & np.isfinite(q_opt).all(axis=1)
    err = orientation_errors(q_est[mask], q_opt[mask])
    return {k: float(np.degrees(np.sqrt(np.mean(v**2)))) for k, v in err.items()}


def _vqf(trial: dict, offline: bool, params: dict | None = None) -> dict[str, np.ndarray] | None:
    """VQF's 6-D and 9-D quaternions (causal, or the offline smoother); None if the package is absent."""
    try:
        from vqf import VQF, offlineVQF  # comparison only
    except ImportError:
        return None
    c = np.ascontiguousarray
    gyr, acc, mag = c(trial["gyr"]), c(trial["acc"]), c(trial["mag"])
    if offline:
        return offlineVQF(gyr, acc, mag, 1.0 / trial["rate"], params or None)
    return VQF(1.0 / trial["rate"], **(params or {})).updateBatch(gyr, acc, mag)


class Broad:
    """The BROAD trials of a folder, in memory, and the filter's scores on them: each configuration
    runs once (6-D scores do not depend on the ``mag_*`` parameters, so those share a run)."""

    def __init__(self, broad_dir: Path = BROAD_DIR):
        paths = sorted(Path(broad_dir).glob("*.mat"))
        self.names = [p.stem for p in paths]
        self.trials = [load_trial(p) for p in paths]
        self._runs: dict[tuple, list[dict[str, float]]] = {}
        self._shipped = from_conf(FusionConfig, "fusion")  # its mag_* stand for every 6-D run's

    def scores(self, cfg: FusionConfig, magnetometer: bool) -> list[dict[str, float]]:
        """Per trial: ``{"incl": …}`` without the magnetometer, ``{"total", "heading", "incl"}`` with it (deg)."""
        cfg = dataclasses.replace(cfg, use_magnetometer=magnetometer)
        if not magnetometer:
            cfg = dataclasses.replace(cfg, **{f.name: getattr(self._shipped, f.name) for f in dataclasses.fields(cfg) if f.name.startswith("mag_")})
        key = dataclasses.astuple(cfg)
        if key not in self._runs:
            rows = []
            for trial in self.trials:
                q, _, _ = fuse_recording(trial["acc"], trial["gyr"], trial["mag"] if magnetometer else None, trial["rate"], cfg)
                s = score(q, trial)
                rows.append({"total": s["total"], "heading": s["heading"], "incl": s["inclination"]} if magnetometer else {"incl": s["inclination"]})
            self._runs[key] = rows
        return self._runs[key]

    def figures(self, cfg: FusionConfig) -> list[tuple[float, float]]:
        """Per trial: (6-D inclination, 9-D total) RMSE, deg."""
        return [(a["incl"], b["total"]) for a, b in zip(self.scores(cfg, False), self.scores(cfg, True))]

    def vqf(self, offline: bool, params: dict | None = None) -> list[tuple[float, float]] | None:
        """Per trial: VQF's (6-D inclination, 9-D total) RMSE, deg; None without the package."""
        rows = []
        for trial in self.trials:
            out = _vqf(trial, offline, params)
            if out is None:
                return None
            rows.append((score(out["quat6D"], trial)["inclination"], score(out["quat9D"], trial)["total"]))
        return rows


def objective(figures: list[tuple[float, float]]) -> float:
    """What the search minimises: mean over trials of 6-D inclination / 0.55 + 9-D total / 1.25."""
    return float(np.mean([i6 / TARGET_6D + t9 / TARGET_9D for i6, t9 in figures]))


def candidates(base: FusionConfig, search: dict[str, tuple[float, ...]] = SEARCH) -> list[FusionConfig]:
    """Every combination of the search's values, the other parameters as ``base``."""
    return [dataclasses.replace(base, **dict(zip(search, v))) for v in itertools.product(*search.values())]


def leave_trials_out(broad: Broad, base: FusionConfig, search: dict[str, tuple[float, ...]] = SEARCH) -> dict:
    """Leave-one-trial-out over the trials: per trial, the candidate best on the others, and its
    figures on the trial left out; the pick on all trials; every candidate's mean figures. The
    candidates are named by the values of the searched keys."""
    cands = candidates(base, search)
    table = [broad.figures(c) for c in cands]  # [candidate][trial] -> (i6, t9)

    def picked(c: FusionConfig) -> dict[str, float]:
        return {k: getattr(c, k) for k in search}

    means = [(picked(c), float(np.mean([f[0] for f in t])), float(np.mean([f[1] for f in t]))) for c, t in zip(cands, table)]
    folds = []
    for j in range(len(broad.trials)):
        best = min(range(len(cands)), key=lambda c: objective([f for i, f in enumerate(table[c]) if i != j]))
        folds.append({"pick": picked(cands[best]), "incl_6d": table[best][j][0], "total_9d": table[best][j][1]})
    best = min(range(len(cands)), key=lambda c: objective(table[c]))
    return {"folds": folds, "pick": picked(cands[best]), "candidates": means}


def _line(label: str, cells: list[tuple[float, float] | None]) -> str:
    return f"{label:36s}" + "".join("      –      " if c is None else f"  {c[0]:5.2f} {c[1]:5.2f}" for c in cells)


def print_broad_report(cfg: FusionConfig, broad: Broad, loto: bool = True) -> dict:
    """Print the per-trial table (fit, causal, leave-trials-out, VQF causal and offline; 6-D
    inclination and 9-D total RMSE, deg) and the targets; return the means."""
    fit = broad.figures(cfg)
    causal = broad.figures(dataclasses.replace(cfg, smoother="none")) if cfg.smoother != "none" else None
    lto = leave_trials_out(broad, cfg) if loto else None
    held = [(f["incl_6d"], f["total_9d"]) for f in lto["folds"]] if lto else None
    vqf, vqf_off = broad.vqf(False), broad.vqf(True)
    cols = [("fit", fit), ("causal EKF", causal), ("left out", held), ("VQF causal", vqf), ("VQF offline", vqf_off)]
    cols = [(n, c) for n, c in cols if c is not None]
    print(f"BROAD RMSE, deg: 6-D inclination, 9-D total per column (smoother {cfg.smoother}; one parameter set)")
    print(f"{'trial':36s}" + "".join(f"  {n:>11s}" for n, _ in cols))
    for i, name in enumerate(broad.names):
        print(_line(name, [c[i] for _, c in cols]))
    means = {n: (float(np.mean([f[0] for f in c])), float(np.mean([f[1] for f in c]))) for n, c in cols}
    print(_line("mean", list(means.values())))
    if lto:
        print(f"leave-trials-out: each trial with the pick of a search over {len(lto['candidates'])} combinations of "
              + ", ".join(f"{k} {v}" for k, v in SEARCH.items()) + " on the other five")  # fmt: skip
        print("  the combinations on all six, mean 6-D inclination / 9-D total:")
        for values, i6, t9 in lto["candidates"]:
            print("    " + ", ".join(f"{k} {v:g}" for k, v in values.items()) + f": {i6:.3f} / {t9:.3f}")
        print("  picks:")
        for name, f in zip(broad.names, lto["folds"]):
            print(f"  {name:34s} " + ", ".join(f"{k} {v:g}" for k, v in f["pick"].items()))
        same = all(getattr(cfg, k) == v for k, v in lto["pick"].items())
        print("  pick on all six: " + ", ".join(f"{k} {v:g}" for k, v in lto["pick"].items())
              + ("  (= these parameters)" if same else "  (NOT these parameters)"))  # fmt: skip
    if cfg.smoother == "rts":
        for label in ("left out", "fit"):
            if label in means:
                i6, t9 = means[label]
                ok = i6 <= TARGET_6D and t9 <= TARGET_9D
                print(f"targets ({label}): mean 6-D inclination {i6:.2f} <= {TARGET_6D}, mean 9-D total {t9:.2f} <= {TARGET_9D}   {'PASS' if ok else 'FAIL'}")
    print("BROAD README: <= 1.5 / <= 4.0\n")
    return means


def print_ablation(cfg: FusionConfig, broad: Broad) -> None:
    """Mean 6-D inclination / 9-D total RMSE (deg) with each term changed (``ABLATION``), ours
    smoothed and causal, VQF's offline and causal."""

    def mean(rows):
        return None if rows is None else (float(np.mean([r[0] for r in rows])), float(np.mean([r[1] for r in rows])))

    print("Ablation, mean RMSE over the trials, deg: 6-D inclination, 9-D total per column")
    print(f"{'term':52s}" + "".join(f"  {n:>11s}" for n in ("EKF smoothed", "EKF causal", "VQF offline", "VQF causal")))
    for label, ours, theirs in ABLATION:
        cells = [None, None]
        if ours is not None:
            c = dataclasses.replace(cfg, **ours)
            cells = [mean(broad.figures(c)), mean(broad.figures(dataclasses.replace(c, smoother="none")))]
        cells += [None, None] if theirs is None else [mean(broad.vqf(True, theirs)), mean(broad.vqf(False, theirs))]
        print(f"{label:52s}" + "".join("            –" if x is None else f"  {x[0]:5.2f} {x[1]:5.2f}" for x in cells), flush=True)
    print()


def moving_sensor(seconds: float, rate_hz: float = 100.0, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Readings (acc m/s², gyr rad/s, mag µT; sensor frame) of a sensor turning and tilting in a
    steady field: consistent signals, so the filter does all its corrections."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate_hz)) / rate_hz
    angles = np.stack([0.5 * t, 0.4 * np.sin(0.7 * t), 0.3 * np.sin(1.1 * t)], axis=1)
    truth = Rotation.from_euler("ZXY", angles)  # sensor -> earth
    steps = (truth[:-1].inv() * truth[1:]).as_rotvec() * rate_hz
    gyr = np.vstack([steps, steps[-1:]]) + rng.normal(0, 0.003, (len(t), 3)) + 0.01
    acc = truth.inv().apply([0.0, 0.0, 9.81]) + rng.normal(0, 0.05, (len(t), 3))
    mag = truth.inv().apply([0.0, 20.0, -45.0]) + rng.normal(0, 0.3, (len(t), 3))
    return acc, gyr, mag


def throughput(cfg: FusionConfig, seconds: float = 600.0, rate_hz: float = 100.0, magnetometer: bool = True,
               seed: int = 0) -> dict[str, float]:  # fmt: skip
    """Samples/s of one sensor through ``fuse_recording`` (wall and CPU time of this process)."""
    acc, gyr, mag = moving_sensor(seconds, rate_hz, seed)
    c = dataclasses.replace(cfg, use_magnetometer=magnetometer)
    wall, cpu = time.perf_counter(), time.process_time()
    fuse_recording(acc, gyr, mag if magnetometer else None, rate_hz, c)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"samples": len(acc), "wall_per_s": len(acc) / wall, "cpu_per_s": len(acc) / cpu}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--broad", type=Path, default=BROAD_DIR)
    p.add_argument("--seconds", type=float, default=600.0, help="length of the throughput recording, s")
    p.add_argument("--no-loto", action="store_true", help="skip the leave-trials-out search")
    p.add_argument("--ablation", action="store_true", help="also print the term-by-term comparison with VQF")
    args = p.parse_args(argv)
    cfg = load_typed(FusionConfig, "fusion", args.params)

    if args.broad.exists():
        broad = Broad(args.broad)
        print_broad_report(cfg, broad, loto=not args.no_loto)
        if args.ablation:
            print_ablation(cfg, broad)
    else:
        print(f"{args.broad} not found: BROAD accuracy skipped\n")

    print(f"throughput, one sensor, 100 Hz, {args.seconds:g} s recording, smoother {cfg.smoother} (target >= 10,000 samples/s)")
    for mag in (False, True):
        tp = throughput(cfg, args.seconds, magnetometer=mag)
        print(f"  {'9-D' if mag else '6-D'}: {tp['wall_per_s']:9,.0f} samples/s wall, {tp['cpu_per_s']:9,.0f} samples/s CPU")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
