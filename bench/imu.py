"""IMU benchmark: joint-angle accuracy of the data stages, filter accuracy/throughput, real data.

    python -m bench.imu [--params params.yaml] [--raw raw] [--endrei ../shared/data/endrei2025]
                        [--broad ../shared/data/broad] [--seconds 60] [--no-fusion | --fusion-only]

1. Every shipped subject with ``*.truth.csv`` (raw/virtual_01): ingest -> fuse -> reference run in a
   temporary directory with the parameters as they are, and the reference's RMSE (deg, at the
   simulation rate) against the generator's true angles per recording; target <= 2° for SFE, SAA,
   SEIR and EFE. Then diagnostics that tell the stages apart, each a max-over-recordings RMSE row:
   the same chain without magnetometer; the same filter output with each take's true start pose
   given to the calibration; and, for a generated subject (regenerated from its seed, checked
   against the shipped truth), the true sensor orientations through the calibration alone.
   A subject with ``tremor.truth.yaml`` (raw/virtual_02) also runs the tremor stage, with and
   without magnetometer: dominant frequency error (target <= 0.2 Hz), per-joint amplitude error
   (target <= 15 %) and whether the tremor axes are found exactly. Its truth angles include the
   tremor, so the reference RMSE is against what the arm did, tremor and all.
2. The orientation filter's own figures, from bench/fusion.py: BROAD accuracy per trial, the
   parameters as they are (fit to the six trials) and leave-trials-out (each trial with the pick of
   a small search on the other five), beside the causal filter and VQF causal and offline; throughput.
3. The eight recordings of Endrei et al. 2025 (../shared, skipped where absent): import -> ingest
   -> fuse -> reference, as their subject.yaml says (truth) and forced through the IMU chain.
The machine may be shared: timings are noisy, accuracies are not.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy.spatial.transform import Rotation

from pipeline.config import PARAMS_FILE, load_params, typed
from pipeline.imu.reference import (
    ANGLE_COLUMNS,
    Recording,
    ReferenceConfig,
    SensorStream,
    calibrate_subject,
    load_recordings,
    recording_joint_angles,
    reference_from_truth,
)
from pipeline.imu.calibration import pose_rotations
from pipeline.imu.resample import resample
from pipeline.io import read_parquet_metadata

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
TARGET_DEG = 2.0
TARGET_JOINTS = ("SFE_deg", "SAA_deg", "SEIR_deg", "EFE_deg")


# --- helpers -----------------------------------------------------------------------------------


def _quiet(fn, *args) -> int:
    """Run a stage's main() with its log and stderr captured; raise with them if it fails."""
    import logging

    buf = io.StringIO()
    logging.disable(logging.INFO)
    try:
        with contextlib.redirect_stderr(buf):
            rc = fn(list(args))
    finally:
        logging.disable(logging.NOTSET)
    if rc != 0:
        raise RuntimeError(f"{fn.__module__} {' '.join(args)} failed: {buf.getvalue().strip()}")
    return rc


def _params_with(params_path: Path, out: Path, **sections) -> Path:
    params = load_params(params_path)
    for key, values in sections.items():
        params[key] = {**params.get(key, {}), **values}
    out.write_text(yaml.safe_dump(params, sort_keys=False))
    return out


def run_chain(raw: Path, subject: str, work: Path, params: Path) -> Path:
    """ingest -> fuse -> reference of one subject into ``work``; returns the reference parquet."""
    from pipeline.stages import fuse, ingest, reference

    imu, ori, ref = work / "imu", work / "orientation", work / "reference"
    _quiet(ingest.main, subject, "--params", str(params), "--raw", str(raw), "--out", str(imu))
    _quiet(fuse.main, subject, "--params", str(params), "--imu", str(imu), "--out", str(ori))
    _quiet(reference.main, subject, "--params", str(params), "--raw", str(raw), "--imu", str(imu), "--orientation", str(ori), "--out", str(ref))
    return ref / f"{subject}.parquet"


def rmse_table(ref: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """RMSE (deg) per recording and joint of a reference table against a truth table (same steps)."""
    rows = {}
    for name, g in ref.groupby("recording", sort=False):
        h = truth[truth.recording == name]
        n = min(len(g), len(h))
        err = g[list(ANGLE_COLUMNS)].to_numpy()[:n] - h[list(ANGLE_COLUMNS)].to_numpy()[:n]
        rows[name] = np.sqrt(np.mean(err**2, axis=0))
    return pd.DataFrame.from_dict(rows, orient="index", columns=[c[:-4] for c in ANGLE_COLUMNS])


def print_tremor_figures(raw: Path, subject: str, work: Path, params: Path, label: str) -> dict:
    """Run the tremor stage on ``work``'s chain outputs and print its figures against tremor.truth.yaml."""
    import json

    from pipeline.stages import tremor

    out = work / "tremor"
    _quiet(tremor.main, subject, "--params", str(params), "--raw", str(raw), "--imu", str(work / "imu"),
           "--orientation", str(work / "orientation"), "--out", str(out))  # fmt: skip
    doc = json.loads((out / f"{subject}.json").read_text())
    truth = yaml.safe_load((raw / subject / "tremor.truth.yaml").read_text())
    df = abs(doc["dominant_hz"] - truth["frequency_hz"]) if doc["dominant_hz"] is not None else float("inf")
    rel = {j: doc["joints"][j]["amplitude_deg"] / a - 1 for j, a in truth["amplitude_deg"].items()}
    exact = doc["axes"] == truth["axes"]
    ok = df <= 0.2 and all(abs(r) <= 0.15 for r in rel.values()) and exact
    print(f"  tremor, {label}: dominant {doc['dominant_hz']} Hz (true {truth['frequency_hz']:g}, error {df:.3f} Hz); "
          + ", ".join(f"{j} {doc['joints'][j]['amplitude_deg']:.3f} deg ({100 * r:+.1f} %)" for j, r in rel.items())
          + f"; axes {doc['axes']} {'exact' if exact else 'WRONG, true ' + str(truth['axes'])}"
          + f"   {'PASS' if ok else 'FAIL'} (<= 0.2 Hz, <= 15 %, exact axes)")  # fmt: skip
    return {"frequency_error_hz": df, "amplitude_error": rel, "axes_exact": exact}


def _print_table(table: pd.DataFrame, title: str) -> None:
    print(title)
    print(f"  {'recording':30s}" + "".join(f"{c:>7s}" for c in table.columns))
    for name, row in table.iterrows():
        print(f"  {name:30s}" + "".join(f"{v:7.2f}" for v in row))
    _print_max(table, "max")


def _print_max(table: pd.DataFrame, label: str) -> None:
    worst = table.max()
    ok = all(worst[j[:-4]] <= TARGET_DEG for j in TARGET_JOINTS)
    print(f"  {label:30s}" + "".join(f"{v:7.2f}" for v in worst) + f"   {'PASS' if ok else 'FAIL'} (<= {TARGET_DEG:g}° SFE SAA SEIR EFE)")


def _angles_to_steps(rec: Recording, q_rad: np.ndarray, cfg: ReferenceConfig) -> pd.DataFrame:
    t, q = resample(rec.t, np.rad2deg(q_rad), cfg.rate_hz, cfg.lowpass_hz)
    return pd.DataFrame({"recording": rec.name, **{c: q[:, i] for i, c in enumerate(ANGLE_COLUMNS)}})


def _diagnostic_rows(recs: list[Recording], nominal: dict, magnetometer: bool, cfg: ReferenceConfig, truth: pd.DataFrame) -> pd.DataFrame:
    calib = calibrate_subject(recs, nominal, magnetometer, cfg.heading, cfg.calibration)
    ref = pd.concat([_angles_to_steps(r, recording_joint_angles(r, calib, cfg.calibration), cfg) for r in recs], ignore_index=True)
    return rmse_table(ref, truth)


def _truth_poses(raw_dir: Path, recs: list[Recording]) -> None:
    """Give every recording its true start pose (first row of its truth file)."""
    for r in recs:
        first = pd.read_csv(raw_dir / f"{r.name}.truth.csv", nrows=1)
        pose = pose_rotations({c[:-4]: float(first[c].iloc[0]) for c in ANGLE_COLUMNS})
        r.pose = {s: pose[s] for s in r.sensors}


# --- 1. virtual subject ------------------------------------------------------------------------


def true_orientation_recordings(raw_dir: Path, shared_heading: bool, rng: np.random.Generator) -> list[Recording] | None:
    """Recordings with the generator's true sensor orientations (regenerated from the seed named in
    subject.yaml's description); None where that is not possible or does not match the files."""
    try:
        from pipeline.imu import virtual_subject as vs
        from pipeline.imu.formats import MOVEMENTS
    except ImportError:
        return None
    spec = yaml.safe_load((raw_dir / "subject.yaml").read_text())
    m = re.search(r"--seed (\d+)", str(spec.get("description", "")))
    if not m:
        return None
    tremor_truth = raw_dir / vs.TREMOR_TRUTH_FILE
    tremor = None
    if tremor_truth.exists():
        t = yaml.safe_load(tremor_truth.read_text())
        tremor = vs.VirtualTremor(t["frequency_hz"], t["harmonic_ratio"], tuple(t["peak_amplitude_deg"].items()),
                                  t["modulation_depth"], t["modulation_hz"])  # fmt: skip
    cfg = vs.GeneratorConfig(sample_rate_hz=float(spec["sample_rate_hz"]), tremor=tremor)
    gen = np.random.default_rng(int(m.group(1)))
    errors = vs.draw_sensor_errors(cfg.sensors, cfg.noise, gen)
    heading = gen.uniform(0, 2 * np.pi)
    pose, overrides = vs.draw_calibration_pose(gen)
    segment = {s.id: s.segment for s in cfg.sensors}
    recs = []
    for movement in MOVEMENTS:
        for take in range(1, cfg.takes + 1):
            name = f"{movement}_{take}"
            rest = vs.pose_vector(movement, pose, overrides)
            sim = vs.simulate_recording(movement, cfg, errors, heading + gen.normal(0, 0.2), gen, rest)
            path = raw_dir / f"{name}.truth.csv"
            if not path.exists():
                return None
            shipped = pd.read_csv(path)[list(ANGLE_COLUMNS)].to_numpy()
            if shipped.shape != sim.q_deg.shape or np.abs(shipped - sim.q_deg).max() > 1e-3:
                return None  # the generator changed since the files were written
            sensors = {}
            for sid, seg in segment.items():
                r = sim.orientation[sid]
                if not shared_heading:
                    r = Rotation.from_euler("z", rng.uniform(-np.pi, np.pi)) * r
                sensors[seg] = SensorStream(r, sim.signals[sid]["gyr"] - errors[sid].gyr_bias)
            recs.append(Recording(name, movement, take, sim.t - sim.t[0], cfg.sample_rate_hz, sensors, {}))
    return recs


def bench_virtual(raw: Path, params: Path) -> None:
    params_dict = load_params(params)
    cfg = typed(ReferenceConfig, params_dict.get("reference"), params, "reference")
    subjects = [p.parent.name for p in sorted(raw.glob("*/subject.yaml")) if list(p.parent.glob("*.truth.csv"))]
    subjects = [s for s in subjects if (yaml.safe_load((raw / s / "subject.yaml").read_text()) or {}).get("reference_source", "imu") == "imu"]
    if not subjects:
        print(f"1. no subject with *.truth.csv and reference_source imu under {raw}: skipped\n")
        return
    from pipeline.imu.reference import calibration_poses, nominal_mountings

    for subject in subjects:
        raw_dir = raw / subject
        truth, _ = reference_from_truth(subject, raw_dir, cfg)
        with tempfile.TemporaryDirectory(prefix="bench-imu-") as tmp:
            work = Path(tmp)
            ref_path = run_chain(raw, subject, work, params)
            ref = pd.read_parquet(ref_path)
            meta = read_parquet_metadata(ref_path)
            _print_table(rmse_table(ref, truth), f"1. {subject}: reference RMSE vs truth, deg (generator -> ingest -> EKF -> reference; heading: {meta['calibration']['heading']})")
            print("  diagnostics (max over recordings):")
            nomag = _params_with(params, work / "nomag.yaml", fusion={"use_magnetometer": False})
            table = rmse_table(pd.read_parquet(run_chain(raw, subject, work / "nomag", nomag)), truth)
            _print_max(table, "EKF without magnetometer")
            if (raw_dir / "tremor.truth.yaml").exists():
                for label, w, p in (("with magnetometer", work, params), ("without magnetometer", work / "nomag", nomag)):
                    print_tremor_figures(raw, subject, w, p, label)
            # Same filter outputs, but each take's true start pose handed to the calibration.
            imu_p = work / "imu" / f"{subject}.parquet"
            imu, imu_meta = pd.read_parquet(imu_p), read_parquet_metadata(imu_p)
            pose, overrides = calibration_poses(raw_dir / "subject.yaml")
            for ori_p, label in ((work / "orientation", "EKF, true start poses"), (work / "nomag/orientation", "  without magnetometer")):
                ori, ori_meta = pd.read_parquet(ori_p / f"{subject}.parquet"), read_parquet_metadata(ori_p / f"{subject}.parquet")
                recs = load_recordings(imu, ori, float(ori_meta["sample_rate_hz"]), pose, overrides)
                nominal = nominal_mountings(imu_meta, list(recs[0].sensors))
                _truth_poses(raw_dir, recs)
                _print_max(_diagnostic_rows(recs, nominal, bool(ori_meta.get("magnetometer")), cfg, truth), label)
        rng = np.random.default_rng(0)
        for shared, label in ((True, "true orient., shared heading"), (False, "true orient., own headings")):
            recs = true_orientation_recordings(raw_dir, shared, rng)
            if recs is None:
                print("  true orientations: skipped (not a generated subject, or the generator changed)")
                break
            for r in recs:
                p = pose_rotations({**pose, **overrides.get(r.movement, {})})
                r.pose = {s: p[s] for s in r.sensors}
            _print_max(_diagnostic_rows(recs, nominal, shared, cfg, truth), label)
            _truth_poses(raw_dir, recs)
            _print_max(_diagnostic_rows(recs, nominal, shared, cfg, truth), "  + true start poses")
        print()


# --- 2. filter ---------------------------------------------------------------------------------


def bench_fusion(params: Path, broad: Path | None, seconds: float) -> None:
    try:
        from bench import fusion
        from pipeline.imu.ekf import FusionConfig
    except ImportError as exc:
        print(f"2. orientation filter: bench/fusion.py not importable ({exc}): skipped\n")
        return
    from pipeline.config import load_typed

    cfg = load_typed(FusionConfig, "fusion", params)
    broad = broad or fusion.BROAD_DIR
    print("2. orientation filter")
    if broad.exists():
        fusion.print_broad_report(cfg, fusion.Broad(broad))
    else:
        print(f"   {broad} not found: BROAD accuracy skipped")
    for mag in (False, True):
        tp = fusion.throughput(cfg, seconds, magnetometer=mag)
        print(f"   throughput {'9-D' if mag else '6-D'}: {tp['cpu_per_s']:,.0f} samples/s per sensor (CPU time; target >= 10,000)")
    print()


# --- 3. real recordings ------------------------------------------------------------------------


def bench_endrei(src: Path, params: Path) -> None:
    if not src.exists():
        print(f"3. {src} not found (../shared absent): Endrei et al. recordings skipped")
        return
    from pipeline.imu.endrei import import_endrei

    with tempfile.TemporaryDirectory(prefix="bench-endrei-") as tmp:
        work = Path(tmp)
        raw = work / "raw"
        import_endrei(src, raw / "endrei2025")
        for label, p in (("as imported (truth)", params), ("forced through the IMU chain", _params_with(params, work / "imu.yaml", reference={"source": "imu"}))):
            out = run_chain(raw, "endrei2025", work / label.split()[0], p)
            ref = pd.read_parquet(out)
            meta = read_parquet_metadata(out)
            span = ref[list(ANGLE_COLUMNS)].agg(["min", "max"])
            print(f"3. endrei2025 {label}: {ref['recording'].nunique()} recordings, {len(ref)} steps at {meta['rate_hz']:g} Hz, "
                  f"source {meta['source']}; range " + ", ".join(f"{c[:-4]} {span[c]['min']:.0f}..{span[c]['max']:.0f}" for c in ANGLE_COLUMNS))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--raw", type=Path, default=ROOT / "raw")
    p.add_argument("--endrei", type=Path, default=SHARED / "data" / "endrei2025")
    p.add_argument("--broad", type=Path, default=None, help="BROAD folder (default: bench/fusion.py's)")
    p.add_argument("--seconds", type=float, default=60.0, help="length of the throughput recording, s")
    parts = p.add_mutually_exclusive_group()
    parts.add_argument("--no-fusion", action="store_true", help="skip part 2 (BROAD, throughput)")
    parts.add_argument("--fusion-only", action="store_true", help="run part 2 alone")
    args = p.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if not args.fusion_only:
        bench_virtual(args.raw, args.params)
    if not args.no_fusion:
        bench_fusion(args.params, args.broad, args.seconds)
    if not args.fusion_only:
        bench_endrei(args.endrei, args.params)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
