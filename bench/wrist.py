"""Wrist tremor benchmark: the virtual wrist subject against its truth, real wrist recordings,
agreement with ParaDigMa, and the amplitude's bias over modulation depth and frequency.

    python -m bench.wrist [--params params.yaml] [--raw raw] [--shared ../shared]
                          [--paradigma-python .venv-paradigma/bin/python] [--no-sweep]

1. The shipped wrist subjects (raw/*/ with a ``segment: wrist`` sensor and tremor.truth.yaml,
   raw/virtual_03) through pipeline.tremor.wrist, with the accelerometer (gravity cue) and
   without it: frequency (target within 0.2 Hz), amplitude in deg/s (within 10 %), and the share
   of 4 s windows whose at-rest and tremor calls agree with the truth (each >= 95 %).
2. Real recordings read in place from ../shared (skipped where absent): tremorwear's four
   (line 1 the rate, then ``t acc gyr`` in m/s² and rad/s) and Axivity's ``test_data.CWA``
   (read with scikit-digital-health): frequency and amplitude per recording, and the healthy
   one (H1) "no tremor found".
3. ParaDigMa's tremor pipeline on every recording of 1 and 2 (bench/paradigma_tremor.py,
   in-process where ``paradigma`` imports, else in the separate environment): the share of windows
   where both say the same tremor / no tremor (ours: tremor at rest, as ParaDigMa's), and of the
   windows both call tremor, the share whose frequencies agree within 0.25 Hz (targets >= 90 %
   and >= 90 % on every recording).
4. The amplitude's bias over modulation depth 0.1–0.6 × frequency 3.5–8 Hz, on generated
   subjects: the joint-angle path (pipeline.tremor.identify on virtual_02-like truth angles) and
   the wrist path (virtual wrist subjects); target within 5 %.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from pipeline.config import PARAMS_FILE, load_typed
from pipeline.imu.formats import UNIT_TO_SI
from pipeline.tremor.identify import RecordingAngles, TremorIdentificationConfig, identify
from pipeline.tremor.wrist import WristRecording, wrist_document

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TREMOR_EXO_SHARED", ROOT.parent / "shared"))  # as tests/conftest.py
RUNNER = Path(__file__).with_name("paradigma_tremor.py")
PARADIGMA_VENV_PYTHON = ROOT / ".venv-paradigma" / "bin" / "python"
_NAME_RE = re.compile(r"^(?P<task>[a-z0-9_]+?)(?:_(?P<take>[0-9]+))?$")


# --- readers (until ingest reads wrist subjects) ------------------------------------------------


def wrist_sensor(raw_dir: Path) -> dict | None:
    """subject.yaml's sensor where the subject has exactly one, on the wrist; else None."""
    spec = yaml.safe_load((raw_dir / "subject.yaml").read_text()) or {}
    sensors = spec.get("sensors") or []
    return sensors[0] if len(sensors) == 1 and sensors[0].get("segment") == "wrist" else None


def read_wrist_subject(raw_dir: Path) -> list[WristRecording]:
    """Every ``<task>[_<take>].csv`` of a wrist subject, in SI units."""
    spec = yaml.safe_load((raw_dir / "subject.yaml").read_text())
    sensor = wrist_sensor(raw_dir)
    rate, sid, units = float(spec["sample_rate_hz"]), sensor["id"], sensor["units"]
    out = []
    for path in sorted(raw_dir.glob("*.csv")):
        m = _NAME_RE.match(path.stem)
        df = pd.read_csv(path)
        acc, gyr = ([f"{sid}_{q}_{a}" for a in "xyz"] for q in ("acc", "gyr"))
        out.append(WristRecording(
            path.stem, df["time"].to_numpy(), df[gyr].to_numpy() * UNIT_TO_SI["gyr"][units["gyr"]],
            df[acc].to_numpy() * UNIT_TO_SI["acc"][units["acc"]], rate, m["task"], int(m["take"]) if m["take"] else None, path,
        ))  # fmt: skip
    return out


def read_tremorwear(path: Path) -> WristRecording:
    """A tremorwear .txt: line 1 the measured rate (Hz; its ``t`` column is a nominal grid, not the
    clock), then ``t acc_x acc_y acc_z gyr_x gyr_y gyr_z`` in ms, m/s², rad/s."""
    with path.open() as f:
        rate = float(f.readline())
    d = np.loadtxt(path, skiprows=1)
    task = path.stem.split("_", 1)[1]
    return WristRecording(path.stem, np.arange(len(d)) / rate, d[:, 4:7], d[:, 1:4], rate, task, None, path)


def read_cwa(path: Path) -> WristRecording:
    """An Axivity .cwa file (scikit-digital-health's reader: acc in g, gyro in deg/s)."""
    from skdh.io import ReadCwa

    r = ReadCwa().predict(file=str(path))
    if "gyro" not in r:
        raise ValueError(f"{path}: no gyroscope (an AX3): the wrist tremor needs the gyro")
    t = np.asarray(r["time"], float)
    rate = (len(t) - 1) / (t[-1] - t[0])  # the device clock's mean rate (the nominal is r["fs"])
    return WristRecording(path.stem, t - t[0], np.deg2rad(r["gyro"]), r["accel"] * UNIT_TO_SI["acc"]["g"], rate, "unlabelled", None, path)


def without_gravity_cue(recs: list[WristRecording]) -> list[WristRecording]:
    return [replace(r, acc_m_s2=None) for r in recs]


# --- ParaDigMa ---------------------------------------------------------------------------------


def paradigma_mode(python: Path | None) -> tuple[str, Path | None]:
    """('in-process', None), ('subprocess', interpreter) or ('absent', None)."""
    if python is not None:
        return "subprocess", python
    if importlib.util.find_spec("paradigma") is not None:
        return "in-process", None
    if PARADIGMA_VENV_PYTHON.exists():
        return "subprocess", PARADIGMA_VENV_PYTHON
    return "absent", None


def paradigma_windows(rec: WristRecording, mode: str, python: Path | None) -> list[dict]:
    """ParaDigMa's per-window results for ``rec`` (bench/paradigma_tremor.py's JSON windows)."""
    if mode == "in-process":
        from bench import paradigma_tremor

        return paradigma_tremor.windows(np.asarray(rec.t, float), np.asarray(rec.gyr_rad_s, float))
    with tempfile.TemporaryDirectory(prefix="bench-paradigma-") as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.json"
        np.savez(src, t=rec.t, gyr=rec.gyr_rad_s, rate_hz=rec.rate_hz)
        proc = subprocess.run([str(python), str(RUNNER), str(src), str(dst)], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"ParaDigMa runner failed on {rec.name}: {proc.stderr.strip()[-2000:]}")
        return json.loads(dst.read_text())["windows"]


def agreement(ours: list[dict], theirs: list[dict], window_s: float, tolerance_hz: float = 0.25) -> dict:
    """Per-window agreement of our calls (tremor at rest) with ParaDigMa's (``tremor``), each of our
    windows paired with ParaDigMa's nearest in start time (within half a window: ParaDigMa resamples
    to its own 100 Hz grid)."""
    pairs = []
    starts = np.array([v["start_s"] for v in theirs])
    for w in ours:
        if starts.size and np.abs(starts - w["start_s"]).min() < window_s / 2:
            pairs.append((w, theirs[int(np.argmin(np.abs(starts - w["start_s"])))]))
    same = [(w["tremor"] and w["at_rest"]) == v["tremor"] for w, v in pairs]
    both = [(w, v) for w, v in pairs if w["tremor"] and w["at_rest"] and v["tremor"]]
    close = [abs(w["dominant_hz"] - v["freq_peak_hz"]) <= tolerance_hz for w, v in both]
    return {
        "windows": len(pairs), "same_call": float(np.mean(same)) if same else float("nan"),
        "ours_tremor": sum((w["tremor"] and w["at_rest"]) for w, _ in pairs), "theirs_tremor": sum(v["tremor"] for _, v in pairs),
        "both_tremor": len(both), "frequency_close": float(np.mean(close)) if close else float("nan"),
        "disagree_at_s": [w["start_s"] for (w, v), s in zip(pairs, same) if not s],
    }  # fmt: skip


# --- 1. virtual wrist subject ------------------------------------------------------------------


def _share(a: list[bool], b: list[bool]) -> float:
    return float(np.mean(np.array(a) == np.array(b)))


def bench_virtual(raw: Path, cfg: TremorIdentificationConfig) -> list[tuple[str, WristRecording]]:
    """Section 1; returns the recordings it read (for ParaDigMa)."""
    out = []
    subjects = [p.parent for p in sorted(raw.glob("*/subject.yaml")) if wrist_sensor(p.parent) and (p.parent / "tremor.truth.yaml").exists()]
    if not subjects:
        print(f"1. no wrist subject with tremor.truth.yaml under {raw}: skipped\n")
    for raw_dir in subjects:
        truth = yaml.safe_load((raw_dir / "tremor.truth.yaml").read_text())
        recs = read_wrist_subject(raw_dir)
        out += [(raw_dir.name, r) for r in recs]
        print(f"1. {raw_dir.name}: wrist tremor against tremor.truth.yaml ({truth['frequency_hz']:g} Hz, "
              f"{truth['amplitude_deg_s']:.1f} deg/s = {truth['amplitude_deg']:.3f} deg, modulation {truth['modulation_depth']:g})")  # fmt: skip
        for label, rs in (("with gravity cue", recs), ("gyro only", without_gravity_cue(recs))):
            doc = wrist_document(raw_dir.name, rs, cfg)
            df = abs(doc["frequency_hz"] - truth["frequency_hz"])
            amp = doc["amplitude_deg_s"]["mean"] / truth["amplitude_deg_s"] - 1
            rest, trem = [], []
            for r in doc["recordings"]:
                tw = truth["recordings"][r["recording"]]["windows"]
                rest.append(_share([w["at_rest"] for w in r["windows"]], tw["at_rest"]))
                trem.append(_share([w["tremor"] for w in r["windows"]], tw["tremor"]))
            n = [len(r["windows"]) for r in doc["recordings"]]
            rest_all, trem_all = np.average(rest, weights=n), np.average(trem, weights=n)
            ok = df <= 0.2 and abs(amp) <= 0.10 and min(rest) >= 0.95 and min(trem) >= 0.95
            print(f"  {label:17s} frequency {doc['frequency_hz']:.3f} Hz (error {df:.3f}); amplitude {doc['amplitude_deg_s']['mean']:.2f} deg/s "
                  f"({100 * amp:+.1f} %), {doc['amplitude_deg']['mean']:.3f} deg; harmonic {doc['harmonic_hz']} Hz ratio {doc['harmonic_ratio_rate']} "
                  f"(true {truth['harmonic_ratio_rate']:g}); modulation {doc['modulation_depth']:.3f}, {doc['modulation_hz']} Hz; "
                  f"windows at rest {100 * rest_all:.1f} %, tremor {100 * trem_all:.1f} % agree (worst recording {100 * min(rest):.0f} / "
                  f"{100 * min(trem):.0f} %); rest-tremor share {doc['rest_tremor_share']}   "
                  f"{'PASS' if ok else 'FAIL'} (<= 0.2 Hz, <= 10 %, >= 95 % per recording)")  # fmt: skip
            for r in doc["recordings"]:
                tr = truth["recordings"][r["recording"]]
                print(f"    {r['recording']:10s} {r['frequency_hz']:.3f} Hz, {r['amplitude_deg_s']['mean']:6.2f} deg/s "
                      f"({100 * (r['amplitude_deg_s']['mean'] / tr['amplitude_deg_s'] - 1):+5.1f} %), windows at rest / tremor "
                      f"{sum(w['at_rest'] for w in r['windows'])}/{sum(tr['windows']['at_rest'])} true, "
                      f"{sum(w['tremor'] for w in r['windows'])}/{sum(tr['windows']['tremor'])} true")  # fmt: skip
    print()
    return out


# --- 2. real recordings ------------------------------------------------------------------------


def bench_real(shared: Path, cfg: TremorIdentificationConfig) -> list[tuple[str, WristRecording]]:
    """Section 2; returns the recordings it read (for ParaDigMa)."""
    out = []
    tw = shared / "data" / "wrist" / "tremorwear"
    cwa = shared / "data" / "wrist" / "axivity" / "test_data.CWA"
    if tw.exists():
        out += [("tremorwear", read_tremorwear(p)) for p in sorted(tw.glob("*.txt"))]
    else:
        print(f"2. {tw} not found (../shared absent): tremorwear skipped")
    if cwa.exists():
        try:
            out.append(("axivity", read_cwa(cwa)))
        except ImportError as exc:
            print(f"2. {cwa}: scikit-digital-health not installed ({exc}): skipped")
    else:
        print(f"2. {cwa} not found (../shared absent): skipped")
    if out:
        print("2. real wrist recordings (read in place; no labels): per recording, the tremor windows' or, without one, the "
              "at-rest windows' largest 3–13 Hz component")  # fmt: skip
    for source, rec in out:
        doc = wrist_document(rec.name, [rec], cfg)
        a, b = doc["amplitude_deg_s"], doc["amplitude_deg"]
        print(f"  {source}/{rec.name:16s} {rec.rate_hz:6.1f} Hz, {len(rec.t) / rec.rate_hz:5.1f} s, {doc['windows_total']:3d} windows "
              f"({doc['windows_at_rest']} at rest, {doc['windows_tremor']} tremor): {doc['frequency_hz']:.2f} Hz, "
              f"{a['mean']:.2f} deg/s (p10–p90 {a['p10']:.2f}–{a['p90']:.2f}), {b['mean']:.3f} deg; {doc['status']}")  # fmt: skip
        if rec.name.startswith("H"):
            print(f"    healthy: {'PASS' if not doc['tremor'] else 'FAIL'} (no tremor found)")
    if out:
        print()
    return out


# --- 3. ParaDigMa ------------------------------------------------------------------------------


def bench_paradigma(recordings: list[tuple[str, WristRecording]], cfg: TremorIdentificationConfig, python: Path | None) -> None:
    mode, python = paradigma_mode(python)
    if mode == "absent":
        print("3. ParaDigMa: not installed here nor in .venv-paradigma (make bench-imu builds it): skipped\n")
        return
    print(f"3. agreement with ParaDigMa's tremor pipeline ({mode}{'' if python is None else ', ' + str(python)}), per 4 s window: "
          "same tremor call (ours: tremor at rest) / frequency within 0.25 Hz where both say tremor")  # fmt: skip
    for source, rec in recordings:
        ours = wrist_document(rec.name, [rec], cfg)["recordings"][0]["windows"]
        try:
            theirs = paradigma_windows(rec, mode, python)
        except RuntimeError as exc:
            print(f"  {source}/{rec.name}: ParaDigMa did not run ({exc})")
            continue
        a = agreement(ours, theirs, cfg.wrist.window_s)
        ok = a["same_call"] >= 0.9 and (a["both_tremor"] == 0 or a["frequency_close"] >= 0.9)
        freq = f"{100 * a['frequency_close']:.0f} %" if a["both_tremor"] else "–"
        print(f"  {source}/{rec.name:16s} {a['windows']:3d} windows, tremor ours {a['ours_tremor']:3d} / ParaDigMa {a['theirs_tremor']:3d}: "
              f"same call {100 * a['same_call']:5.1f} %, frequency {freq} of {a['both_tremor']}"
              + (f"; differ at {a['disagree_at_s'][:6]} s" if a["disagree_at_s"] else "")
              + f"   {'PASS' if ok else 'FAIL'} (>= 90 %, >= 90 %)")  # fmt: skip
    print()


# --- 4. amplitude bias -------------------------------------------------------------------------

DEPTHS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
FREQUENCIES = (3.5, 5.0, 6.5, 8.0)


def joint_path_bias(f: float, depth: float, seed: int, cfg: TremorIdentificationConfig) -> float:
    """The largest relative error (by size) of identify's per-joint amplitude on a virtual_02-like subject (the
    generator's movements and tremor at 100 Hz, truth angles + 0.05° noise) against A_j times the
    mean modulation where the tremor is on (tremor.truth.yaml's ``amplitude_deg``)."""
    from pipeline.imu import virtual_subject as vs
    from pipeline.imu.formats import MOVEMENTS
    from pipeline.body import D_NOMINAL, I_NOMINAL, K_NOMINAL

    tremor = vs.VirtualTremor(frequency_hz=f, modulation_depth=depth)
    rng, rate = np.random.default_rng(seed), 100.0
    recs, on = [], []
    for movement in MOVEMENTS:
        for take in (1, 2):
            plan = vs.plan_movement(movement, rng)
            t = np.arange(int(round(plan.duration_s * rate))) / rate
            e = vs.motion_envelope(plan, t)
            dq, mod = vs.tremor_angles_deg(tremor, vs.draw_tremor(rng), e, t)
            q = vs.joint_angles_deg(plan, t) + dq + rng.normal(0, 0.05, dq.shape)
            recs.append(RecordingAngles(f"{movement}_{take}", movement, take, rate, q))
            on.append(mod[e >= 1 - 1e-9])
    doc = identify(recs, (I_NOMINAL, D_NOMINAL, K_NOMINAL), cfg)
    mean_mod = float(np.mean(np.concatenate(on)))
    errors = [doc["joints"][j]["amplitude_deg"] / (a * mean_mod) - 1 for j, a in tremor.amplitudes.items()]
    return max(errors, key=abs)


def wrist_path_bias(f: float, depth: float, seed: int, cfg: TremorIdentificationConfig) -> float:
    """Relative error of the wrist path's amplitude (deg/s) on a virtual wrist subject with this
    tremor against its truth (pipeline.imu.virtual_wrist)."""
    from pipeline.imu import virtual_wrist as vw

    gen = vw.WristGeneratorConfig(tremor=replace(vw.WRIST_TREMOR, frequency_hz=f, modulation_depth=depth))
    rng = np.random.default_rng(seed)
    errors = vw.draw_sensor_errors((vw.WRIST_SENSOR,), gen.noise, rng)[vw.WRIST_SENSOR.id]
    takes = [vw.simulate_take(task, take, segs, gen, errors, 0.0, rng) for task, take, segs in gen.tasks]
    truth = vw.tremor_truth(gen, takes, seed)
    recs = [WristRecording(tk.name, tk.t, tk.gyr, tk.acc, gen.sample_rate_hz, tk.task, tk.take) for tk in takes]
    doc = wrist_document("sweep", recs, cfg)
    return doc["amplitude_deg_s"]["mean"] / truth["amplitude_deg_s"] - 1


def bench_bias(cfg: TremorIdentificationConfig) -> None:
    print("4. amplitude bias over modulation depth × frequency (generated subjects; relative error %, target within 5 %)")
    for label, fn in (("joint-angle path (identify, worst joint)", joint_path_bias), ("wrist path (deg/s)", wrist_path_bias)):
        print(f"  {label}")
        print("    depth " + "".join(f"{f:>8g} Hz" for f in FREQUENCIES))
        worst = 0.0
        for i, d in enumerate(DEPTHS):
            errs = [fn(f, d, 100 * i + k, cfg) for k, f in enumerate(FREQUENCIES)]
            worst = max(worst, *map(abs, errs))
            print(f"    {d:5.1f} " + "".join(f"{100 * e:+9.1f} %" for e in errs))
        print(f"    worst {100 * worst:.1f} %   {'PASS' if worst <= 0.05 else 'FAIL'} (within 5 %)")
    print()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--raw", type=Path, default=ROOT / "raw")
    p.add_argument("--shared", type=Path, default=SHARED)
    p.add_argument("--paradigma-python", type=Path, default=None, help="interpreter of a venv with paradigma (default: this one, else .venv-paradigma)")
    p.add_argument("--no-sweep", action="store_true", help="skip part 4 (the amplitude bias sweep)")
    args = p.parse_args(argv)
    cfg = load_typed(TremorIdentificationConfig, "tremor", args.params)
    recordings = bench_virtual(args.raw, cfg) + bench_real(args.shared, cfg)
    bench_paradigma(recordings, cfg, args.paradigma_python)
    if not args.no_sweep:
        bench_bias(cfg)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
