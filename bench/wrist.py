"""Wrist tremor benchmark: the virtual wrist subject against its truth, real wrist recordings,
agreement with ParaDigMa, the amplitude's bias over modulation depth and frequency, and the
simulator's wrist sensor on a wrist patient's tremor.

    python -m bench.wrist [--params params.yaml] [--raw raw] [--shared ../shared] [--no-sweep]

Every recording is read as the pipeline reads it: ingest (pipeline.imu.ingest: the subject's
layout, validation, SI units, the uniform rate), then the wrist sensor's series of the ingest
table (pipeline.tremor.sensors.wrist_recordings), as the tremor stage does.

1. The shipped wrist subjects (raw/*/ with a wrist or hand sensor, no arm sensors, and
   tremor.truth.yaml: raw/virtual_03) through pipeline.tremor.wrist, with the accelerometer
   (gravity cue) and without it: frequency (target within 0.2 Hz), amplitude in deg/s (within
   10 %), and the share of 4 s windows whose at-rest and tremor calls agree with the truth (each
   >= 95 %).
2. Real recordings read in place from ../shared (skipped where absent), each as a subject of its
   own described by an import description: tremorwear's four (line 1 the rate, then ``t acc gyr``
   in m/s² and rad/s) and Axivity's ``test_data.CWA`` (format cwa, read with
   scikit-digital-health): frequency and amplitude per recording, and the healthy one (H1) "no
   tremor found".
3. ParaDigMa's tremor pipeline (bench/paradigma_tremor.py, in this process: the ``bench`` extra
   installs paradigma) on every recording of 1 and 2: the share of windows where both say the same
   tremor / no tremor (ours: tremor at rest, as ParaDigMa's), and of the windows both call tremor,
   the share whose frequencies agree within 0.25 Hz (targets >= 90 % and >= 90 % on every
   recording).
4. The amplitude's bias over modulation depth 0.1–0.6 × frequency 3.5–8 Hz, on generated
   subjects: the joint-angle path (pipeline.tremor.identify on virtual_02-like truth angles) and
   the wrist path (virtual wrist subjects); target within 5 %.
5. The simulator's wrist sensor (pipeline.sim.wrist_rate) on each subject of 1, its tremor placed
   on one axis and on two (sim.tremor.source patient, nominal anatomy and the patient's figures
   without spread, four synthetic 30 s movements): the wrist path run on the simulated sensor
   against the recorded figures (amplitude target within 3 % on one axis; on two, the recorded
   amplitude in mean square over the episodes' phases).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from pipeline.body import AnatomyConfig
from pipeline.config import PARAMS_FILE, from_conf, load_typed
from pipeline.imu import virtual_subject as vs
from pipeline.imu import virtual_wrist as vw
from pipeline.imu.formats import MOVEMENTS, SUBJECT_FILE, load_subject
from pipeline.imu.ingest import IngestConfig, ingest_subject
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env
from pipeline.sim.wrist_rate import free_arm_sensor
from pipeline.tremor.identify import RecordingAngles, TremorIdentificationConfig, identify
from pipeline.tremor.sensors import sensor_of, tremor_paths, wrist_recordings
from pipeline.tremor.wrist import WristRecording, wrist_document

try:
    from bench import paradigma_tremor
except ImportError as exc:  # paradigma: the bench extra
    paradigma_tremor, PARADIGMA_MISSING = None, str(exc)

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("TREMOR_EXO_SHARED", ROOT.parent / "shared"))  # as tests/conftest.py

#: tremorwear's layout as an import description (docs/raw-format.md): line 1 the measured rate, then
#: ``t acc_x..z gyr_x..z`` (t a nominal grid, not the clock), whitespace-separated, m/s² and rad/s.
TREMORWEAR = {"sensor": {"id": "imu", "segment": "wrist", "units": {"acc": "m/s^2", "gyr": "rad/s"}},
              "import": {"suffix": ".txt", "delimiter": "whitespace", "skip_lines": 1, "header": False,
                         "rate": {"from": "line", "line": 1}, "time": {"column": 1, "unit": "none"},
                         "columns": {"imu": {"acc": [2, 3, 4], "gyr": [5, 6, 7]}}}}  # fmt: skip
#: Axivity's .cwa (the file states its units and rate).
AXIVITY = {"sensor": {"id": "ax6", "segment": "wrist"}, "import": {"format": "cwa"}}


# --- reading: ingest, then the wrist sensor's series --------------------------------------------


def subject_recordings(raw_dir: Path) -> list[WristRecording]:
    """Every recording of the subject in ``raw_dir`` (any task), read as the tremor stage reads it."""
    spec = load_subject(raw_dir)
    segment = tremor_paths(spec.segments).distal
    table, meta = ingest_subject(raw_dir, from_conf(IngestConfig, "ingest"))
    return wrist_recordings(table, meta, segment, {spec.recording_name(p): p for p in spec.recordings()}, raw_dir)


def read_in_place(source: Path, task: str, layout: dict, work: Path) -> WristRecording:
    """One recording of ../shared as a subject of its own (a link to it, named ``<task>``, beside an
    subject.yaml with ``layout``'s sensor and import description), read as the tremor stage reads it."""
    d = work / source.stem
    d.mkdir(parents=True)
    (d / SUBJECT_FILE).write_text(yaml.safe_dump({"subject": source.stem, "sensors": [layout["sensor"]], "import": layout["import"]},
                                                 sort_keys=False))  # fmt: skip
    (d / f"{task}{source.suffix}").symlink_to(source.resolve())
    (rec,) = subject_recordings(d)
    return replace(rec, name=source.stem)


def without_gravity_cue(recs: list[WristRecording]) -> list[WristRecording]:
    return [replace(r, acc_m_s2=None) for r in recs]


# --- ParaDigMa ---------------------------------------------------------------------------------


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


def wrist_subjects(raw: Path) -> list[Path]:
    """The subjects under ``raw`` with a wrist or hand sensor, no arm sensors, and a tremor truth."""
    out = []
    for p in sorted(raw.glob(f"*/{SUBJECT_FILE}")):
        paths = tremor_paths(load_subject(p.parent).segments)
        if paths.distal and not paths.joints and (p.parent / "tremor.truth.yaml").exists():
            out.append(p.parent)
    return out


def bench_virtual(raw: Path, cfg: TremorIdentificationConfig) -> list[tuple[str, WristRecording]]:
    """Section 1; returns the recordings it read (for ParaDigMa)."""
    out = []
    subjects = wrist_subjects(raw)
    if not subjects:
        print(f"1. no wrist subject with tremor.truth.yaml under {raw}: skipped\n")
    for raw_dir in subjects:
        truth = yaml.safe_load((raw_dir / "tremor.truth.yaml").read_text())
        recs = subject_recordings(raw_dir)
        out += [(raw_dir.name, r) for r in recs]
        print(f"1. {raw_dir.name}: wrist tremor against tremor.truth.yaml ({truth['frequency_hz']:g} Hz, "
              f"{truth['amplitude_deg_s']:.1f} deg/s = {truth['amplitude_deg']:.3f} deg, modulation {truth['modulation_depth']:g}); "
              f"read through ingest as the tremor stage reads it")  # fmt: skip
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


def bench_real(shared: Path, cfg: TremorIdentificationConfig, work: Path) -> list[tuple[str, WristRecording]]:
    """Section 2; returns the recordings it read (for ParaDigMa)."""
    out = []
    tw = shared / "data" / "wrist" / "tremorwear"
    cwa = shared / "data" / "wrist" / "axivity" / "test_data.CWA"
    if tw.exists():
        out += [("tremorwear", read_in_place(p, p.stem.split("_", 1)[1], TREMORWEAR, work)) for p in sorted(tw.glob("*.txt"))]
    else:
        print(f"2. {tw} not found (../shared absent): tremorwear skipped")
    if cwa.exists():
        out.append(("axivity", read_in_place(cwa, "unlabelled", AXIVITY, work)))
    else:
        print(f"2. {cwa} not found (../shared absent): skipped")
    if out:
        print("2. real wrist recordings (read in place through ingest, each a subject of its own described by an import "
              "description; no labels): per recording, the tremor windows' or, without one, the at-rest windows' largest "
              "3–13 Hz component")  # fmt: skip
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


def bench_paradigma(recordings: list[tuple[str, WristRecording]], cfg: TremorIdentificationConfig) -> None:
    if paradigma_tremor is None:
        print(f"3. ParaDigMa: not installed ({PARADIGMA_MISSING}; the bench extra installs it): skipped\n")
        return
    print(f"3. agreement with ParaDigMa's tremor pipeline (paradigma {paradigma_tremor.version()}, in-process), per 4 s window: "
          "same tremor call (ours: tremor at rest) / frequency within 0.25 Hz where both say tremor")  # fmt: skip
    for source, rec in recordings:
        ours = wrist_document(rec.name, [rec], cfg)["recordings"][0]["windows"]
        try:
            theirs = paradigma_tremor.windows(np.asarray(rec.t, float), np.asarray(rec.gyr_rad_s, float))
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
    doc = identify(recs, from_conf(AnatomyConfig, "sim.anatomy").matrices(), cfg)  # the nominal body
    mean_mod = float(np.mean(np.concatenate(on)))
    errors = [doc["joints"][j]["amplitude_deg"] / (a * mean_mod) - 1 for j, a in tremor.amplitudes.items()]
    return max(errors, key=abs)


def wrist_path_bias(f: float, depth: float, seed: int, cfg: TremorIdentificationConfig) -> float:
    """Relative error of the wrist path's amplitude (deg/s) on a virtual wrist subject with this
    tremor against its truth (pipeline.imu.virtual_wrist)."""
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


# --- 5. the simulator's wrist sensor on the patient's tremor -----------------------------------

SIM_AXES = ("EFE", "FPS", "SFE-EFE")


def simulated_wrist(doc: dict, axes: str, work: Path, seeds: int = 1) -> dict:
    """The wrist path's figures of the simulator's sensor on ``doc``'s tremor placed on ``axes``:
    four synthetic 30 s movements, nominal anatomy, the patient's figures without spread, zero
    force; ``seeds`` episodes per movement (their amplitudes pooled)."""
    work.mkdir(parents=True, exist_ok=True)
    (work / "patient.json").write_text(json.dumps({**doc, "subject": "patient"}))
    refs = load_references([make_reference_parquet(work, takes=1, n_steps=(1200,))])
    exact = {"frequency_hz": 0.0, "amplitude": [1.0, 1.0], "harmonic_db": 0.0, "modulation_depth": 0.0, "modulation_hz": 0.0}
    sim = {"tremor": {"source": "patient", "patient": "patient", "patient_dir": str(work), "patient_axes": axes, "patient_train": exact},
           "randomisation": {"train": {"anatomy_scale": [1.0, 1.0], "precision": [1.0, 1.0], "shift": [0.0, 0.0]}}}  # fmt: skip
    env = make_vector_env(refs, sim, len(refs), case="auto", assignment="fixed")
    segment = env.patient.wrist.segment
    recs = []
    for seed in range(seeds):
        t, rate = free_arm_sensor(env, segment, seed=seed)
        recs += [WristRecording(f"{r.recording}_{seed}", t, rate[i], None, 1.0 / env.dt) for i, r in enumerate(refs)]
    out = wrist_document("sim", recs, load_typed(TremorIdentificationConfig, "tremor"))
    out["per_episode"] = [r["amplitude_deg_s"]["mean"] for r in out["recordings"]]
    out["torque_nm"], out["torque_harmonic_ratio"] = env.patient.torque_nm, env.patient.harmonic_ratio
    return out


def bench_simulated(raw: Path, cfg: TremorIdentificationConfig, work: Path) -> None:
    subjects = wrist_subjects(raw)
    if not subjects:
        return
    print("5. the simulator's wrist sensor on the patient's tremor (pipeline.sim.wrist_rate; nominal anatomy, the patient's "
          "figures without spread, zero force, four synthetic 30 s movements): the wrist path on the simulated sensor "
          "against the recorded figures")  # fmt: skip
    for raw_dir in subjects:
        recs = subject_recordings(raw_dir)
        doc = wrist_document(raw_dir.name, recs, cfg, sensor_of({"sensors": {}}, tremor_paths(load_subject(raw_dir).segments).distal))
        a0 = doc["amplitude_deg_s"]["mean"]
        print(f"  {raw_dir.name} recorded: {doc['frequency_hz']:.3f} Hz, {a0:.2f} deg/s, harmonic rate ratio {doc['harmonic_ratio_rate']}, "
              f"modulation {doc['modulation_depth']:.3f} at {doc['modulation_hz']} Hz")  # fmt: skip
        for axes in SIM_AXES:
            several = "-" in axes
            sim = simulated_wrist(doc, axes, work / f"{raw_dir.name}_{axes}", seeds=6 if several else 1)
            per = np.array(sim["per_episode"])
            err = (np.sqrt(np.mean(per**2)) if several else sim["amplitude_deg_s"]["mean"]) / a0 - 1
            torque = ", ".join(f"{k} {v:.3f}" for k, v in sim["torque_nm"].items())
            ok = abs(err) <= (0.05 if several else 0.03)
            print(f"    on {axes:8s} fundamental torque {torque} N·m (harmonic ratio {sim['torque_harmonic_ratio']:.3f}): "
                  f"{sim['frequency_hz']:.3f} Hz, {sim['amplitude_deg_s']['mean']:.2f} deg/s "
                  f"({'RMS over ' + str(len(per)) + ' episodes ' if several else ''}{100 * err:+.1f} %; per episode "
                  f"{per.min():.1f}–{per.max():.1f}), harmonic {sim['harmonic_ratio_rate']}, modulation {sim['modulation_depth']:.3f} "
                  f"at {sim['modulation_hz']} Hz   {'PASS' if ok else 'FAIL'} ({'mean square within 5 %' if several else 'within 3 %'})")  # fmt: skip
    print()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--raw", type=Path, default=ROOT / "raw")
    p.add_argument("--shared", type=Path, default=SHARED)
    p.add_argument("--no-sweep", action="store_true", help="skip part 4 (the amplitude bias sweep)")
    args = p.parse_args(argv)
    cfg = load_typed(TremorIdentificationConfig, "tremor", args.params)
    with tempfile.TemporaryDirectory(prefix="bench-wrist-") as tmp:
        recordings = bench_virtual(args.raw, cfg) + bench_real(args.shared, cfg, Path(tmp) / "shared")
        bench_paradigma(recordings, cfg)
        if not args.no_sweep:
            bench_bias(cfg)
        bench_simulated(args.raw, cfg, Path(tmp) / "sim")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
