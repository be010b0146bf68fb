"""A seeded virtual subject with one wrist-worn sensor (acc + gyro, no magnetometer), a known tremor
and known rest / posture / movement windows: what a clinic's wearable records.

The arm, its kinematics and the sensor model are pipeline.imu.virtual_subject's: joint angles q(t)
(pipeline/arm.py), a torso that sways, gyro = the sensor's body rate, acc = its specific force,
plus noise, a gyro bias and a hidden mounting error. The sensor sits on the back of the wrist
(the forearm segment, 0.9 of its length from the elbow); subject.yaml declares it as
``segment: wrist``, with no mounting (a wearable's is not known) and no magnetometer.

Each recording is a free-form task (``rest``, ``posture``, ``drinking``; files ``<task>.csv`` or
``<task>_<take>.csv``) made of segments whose lengths are whole ``WINDOW_S`` windows:

* ``rest``: the forearm on the lap (a pose held, with a slow 0.3° drift);
* ``posture``: the arm held out in front;
* ``move``: minimum-jerk movements between poses (lap, posture, table, mouth: reaching for a cup
  and drinking), the tremor off (a parkinsonian rest tremor pauses during voluntary movement).

Tremor (a ``VirtualTremor`` on EFE and FPS, the generator of pipeline.imu.virtual_subject):
``Δq_j = e(t)·(1 + d·sin(2π f_m t + ψ))·A_j·[sin(2π f t + φ_j) + h·sin(2π·2f t + φ2_j)]`` with e(t)
1 in the segments marked tremor and 0 elsewhere, ramping over 0.5 s centred on the segments'
boundaries. EFE's and FPS's axes are orthogonal, so the wrist's angular rate at the fundamental is
a vector whose oscillation has magnitude ``A = √(Σ A_j²)`` deg, ``2π f A`` deg/s, times the
modulation. The truth (``tremor.truth.yaml``): the tremor's parameters; ``amplitude_deg`` and
``amplitude_deg_s``, A (and 2π f A) times the mean of the modulation over the samples where e = 1
(the mean amplitude where the tremor is on), per recording and pooled; per 4 s window, whether the
arm is at rest (rest or posture) and whether the tremor is on.

CLI: ``python -m pipeline.imu.virtual_wrist --out raw/virtual_03 --seed 3``
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from pipeline import arm
from pipeline.imu.formats import UNIT_TO_SI, Body, SensorSpec, SubjectSpec, Units, write_subject
from pipeline.imu.virtual_subject import (
    _LATERAL,
    NoiseModel,
    VirtualSensor,
    VirtualTremor,
    draw_sensor_errors,
    draw_tremor,
    ideal_signals,
    keyframe_curve,
    min_jerk,
    torso_orientation,
    tremor_angles_deg,
    write_recording_csv,
)
from pipeline.io import atomic_dir, fix_file_modes

WINDOW_S = 4.0  # the truth's window, s (segments are whole windows)
TRUTH_FILE = "tremor.truth.yaml"
RAMP_S = 0.5  # the tremor's on/off ramp, centred on a segment boundary, s

#: Poses (deg, MEASURED_JOINTS order: SFE, SAA, SEIR, EFE, FPS), each drawn ± 3° per recording.
POSES = {
    "lap": (12.0, -8.0, 5.0, 80.0, 20.0),  # forearm resting on the thigh
    "posture": (85.0, -5.0, 0.0, 5.0, 60.0),  # arm held out in front, palm down
    "table": (35.0, -10.0, 5.0, 65.0, 0.0),  # hand at a cup on the table
    "mouth": (30.0, -25.0, 10.0, 130.0, -30.0),  # cup at the mouth
}


@dataclass(frozen=True)
class Segment:
    """Part of a task: ``kind`` rest | posture | move, ``windows`` long; a move goes through
    ``path`` (pose names, from the previous segment's pose), two moves per window so that every
    window of it moves; the tremor is on or off."""

    kind: str
    windows: int
    tremor: bool
    path: tuple[str, ...] = ()

    def __post_init__(self):
        if self.kind == "move" and len(self.path) != 2 * self.windows:
            raise ValueError(f"a move of {self.windows} windows goes through {2 * self.windows} poses, got {self.path}")


def _rest(n: int, tremor: bool = True) -> Segment:
    return Segment("rest", n, tremor)


#: (task, take or None, segments): the shipped recordings.
TASKS: tuple[tuple[str, int | None, tuple[Segment, ...]], ...] = (
    ("rest", 1, (_rest(4), _rest(2, False), _rest(2))),
    ("rest", 2, (_rest(2, False), _rest(5))),
    ("posture", None, (_rest(1), Segment("move", 1, False, ("table", "posture")), Segment("posture", 5, True),
                       Segment("move", 1, False, ("table", "lap")), _rest(1))),
    ("drinking", None, (_rest(2), Segment("move", 3, False, ("table", "mouth", "table", "mouth", "table", "lap")), _rest(2),
                        Segment("move", 2, False, ("table", "mouth", "table", "lap")), _rest(1))),
)  # fmt: skip

WRIST_SENSOR = VirtualSensor("imu1", "forearm", (0.0, -0.03, -0.9 * arm.FOREARM_LENGTH), tuple(map(tuple, _LATERAL)),
                             Units("g", "deg/s", None))  # fmt: skip
WRIST_TREMOR = VirtualTremor(frequency_hz=5.0, harmonic_ratio=0.15, amplitude_deg=(("EFE", 0.8), ("FPS", 2.0)),
                             modulation_depth=0.3, modulation_hz=0.2)  # fmt: skip


@dataclass(frozen=True)
class WristGeneratorConfig:
    sample_rate_hz: float = 100.0
    internal_rate_hz: float = 1000.0
    sway_deg: float = 0.5
    pose_jitter_deg: float = 3.0
    noise: NoiseModel = field(default_factory=NoiseModel)
    tremor: VirtualTremor = WRIST_TREMOR
    tasks: tuple[tuple[str, int | None, tuple[Segment, ...]], ...] = TASKS


def recording_name(task: str, take: int | None) -> str:
    return task if take is None else f"{task}_{take}"


def plan_task(segments: tuple[Segment, ...], rng: np.random.Generator, jitter_deg: float) -> tuple[list[float], list[np.ndarray]]:
    """Keyframes (times s, poses [5] deg) of a task: holds in rest/posture segments, and each
    move's path spread over its segment (one minimum-jerk move of 1.0–1.6 s per half window)."""
    poses = {k: np.array(v) + rng.uniform(-jitter_deg, jitter_deg, 5) for k, v in POSES.items()}
    current = poses["posture"] if segments[0].kind == "posture" else poses["lap"]
    times, values, t = [0.0], [current], 0.0
    for seg in segments:
        length = seg.windows * WINDOW_S
        if seg.kind == "move":
            slot = length / len(seg.path)
            for i, name in enumerate(seg.path):
                move = rng.uniform(1.0, 1.6)
                start = t + i * slot + rng.uniform(0.05, slot - move - 0.05)
                times += [start, start + move]
                values += [current, poses[name]]
                current = poses[name]
        t += length
        times.append(t)
        values.append(current)
    return times, values


def joint_angles(times: list[float], values: list[np.ndarray], t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """q(t) [N, 5] deg through the keyframes, plus a slow drift of ~0.3° on every joint."""
    v = np.array(values)
    q = np.stack([keyframe_curve(t, times, list(v[:, j])) for j in range(5)], axis=1)
    drift_hz, phase = rng.uniform(0.04, 0.1, 5), rng.uniform(0, 2 * np.pi, 5)
    return q + 0.3 * np.sin(2 * np.pi * drift_hz * t[:, None] + phase)


def tremor_switch(segments: tuple[Segment, ...], t: np.ndarray) -> np.ndarray:
    """e(t): 1 in the tremor segments, 0 elsewhere, RAMP_S ramps centred on the boundaries (none at
    the recording's ends)."""
    e = np.zeros_like(t)
    start = 0.0
    for seg in segments:
        end = start + seg.windows * WINDOW_S
        if seg.tremor:
            on = min_jerk((t - (start - RAMP_S / 2)) / RAMP_S) if start > 0 else np.ones_like(t)
            off = 1.0 - min_jerk((t - (end - RAMP_S / 2)) / RAMP_S) if end < t[-1] else np.ones_like(t)
            e += on * off
        start = end
    return np.clip(e, 0.0, 1.0)


@dataclass
class WristTake:
    """One simulated recording at the output rate: times (s), signals in SI units (sensor frame),
    the tremor's modulation where it is fully on, and the window truth."""

    name: str
    task: str
    take: int | None
    t: np.ndarray
    acc: np.ndarray
    gyr: np.ndarray
    modulation_on: np.ndarray
    at_rest: list[bool]
    tremor: list[bool]
    segments: tuple[Segment, ...]


def simulate_take(task: str, take: int | None, segments: tuple[Segment, ...], cfg: WristGeneratorConfig, errors, heading: float,
                  rng: np.random.Generator) -> WristTake:  # fmt: skip
    """Plan and simulate one recording (signals with noise and biases)."""
    duration = sum(s.windows for s in segments) * WINDOW_S
    k = int(round(cfg.internal_rate_hz / cfg.sample_rate_hz))
    dt = 1.0 / (k * cfg.sample_rate_hz)
    n_out = int(round(duration * cfg.sample_rate_hz))
    t_fine = (np.arange((n_out - 1) * k + 3) - 1) * dt
    times, values = plan_task(segments, rng, cfg.pose_jitter_deg)
    q = joint_angles(times, values, t_fine, rng)
    e = tremor_switch(segments, t_fine)
    dq, mod = tremor_angles_deg(cfg.tremor, draw_tremor(rng), e, t_fine)
    r_et = torso_orientation(t_fine, heading, cfg.sway_deg, rng)
    sig = ideal_signals(q + dq, r_et, dt, (WRIST_SENSOR,), {WRIST_SENSOR.id: errors.misalignment}, np.zeros(3))[WRIST_SENSOR.id]
    pick = 1 + k * np.arange(n_out)
    nz = cfg.noise
    acc = sig["acc"][pick] + errors.acc_bias + rng.normal(0, nz.acc_sigma, (n_out, 3))
    gyr = sig["gyr"][pick] + errors.gyr_bias + rng.normal(0, nz.gyr_sigma, (n_out, 3))
    on = e[pick] >= 1.0 - 1e-9
    rest = [s.kind in ("rest", "posture") for s in segments for _ in range(s.windows)]
    trem = [s.tremor for s in segments for _ in range(s.windows)]
    return WristTake(recording_name(task, take), task, take, t_fine[pick], acc, gyr, mod[pick][on], rest, trem, segments)


def tremor_truth(cfg: WristGeneratorConfig, takes: list[WristTake], seed: int) -> dict:
    """The document of ``tremor.truth.yaml`` (module docstring)."""
    tr = cfg.tremor
    peak = float(np.sqrt(sum(a**2 for a in tr.amplitudes.values())))
    rate = 2 * np.pi * tr.frequency_hz

    def amplitudes(mod: np.ndarray) -> dict:
        m = float(np.mean(mod)) if mod.size else 0.0
        return {"amplitude_deg": round(peak * m, 4), "amplitude_deg_s": round(rate * peak * m, 3)}

    recordings = {}
    for tk in takes:
        start, segs = 0.0, []
        for s in tk.segments:
            end = start + s.windows * WINDOW_S
            segs.append({"start_s": start, "end_s": end, "activity": s.kind, "tremor": s.tremor})
            start = end
        recordings[tk.name] = {"task": tk.task, "take": tk.take, "duration_s": float(len(tk.t) / cfg.sample_rate_hz),
                               **amplitudes(tk.modulation_on), "segments": segs,
                               "windows": {"at_rest": tk.at_rest, "tremor": tk.tremor}}  # fmt: skip
    return {
        "generator": f"python -m pipeline.imu.virtual_wrist --seed {seed}",
        "frequency_hz": tr.frequency_hz,
        "harmonic_hz": 2 * tr.frequency_hz,
        "harmonic_ratio_angle": tr.harmonic_ratio,
        "harmonic_ratio_rate": 2 * tr.harmonic_ratio,
        "modulation_depth": tr.modulation_depth,
        "modulation_hz": tr.modulation_hz,
        "joint_peak_amplitude_deg": {j: float(a) for j, a in tr.amplitudes.items()},
        "peak_amplitude_deg": round(peak, 4),
        **amplitudes(np.concatenate([tk.modulation_on for tk in takes])),
        "window_s": WINDOW_S,
        "recordings": recordings,
    }


def subject_spec(name: str, cfg: WristGeneratorConfig, seed: int) -> SubjectSpec:
    units = WRIST_SENSOR.units
    sensor = SensorSpec(
        id=WRIST_SENSOR.id, segment="wrist", units=units,
        acc_range=round(16.0 * 9.80665 / UNIT_TO_SI["acc"][units.acc], 4),
        gyr_range=round(float(np.deg2rad(2000.0) / UNIT_TO_SI["gyr"][units.gyr]), 4),
        model="virtual wrist IMU (pipeline.imu.virtual_wrist)",
    )  # fmt: skip
    tr = cfg.tremor
    return SubjectSpec(
        name=name, sample_rate_hz=cfg.sample_rate_hz, sensors=(sensor,),
        body=Body(height_m=1.74, mass_kg=76.0, upper_arm_length_m=arm.UPPER_ARM_LENGTH, forearm_length_m=arm.FOREARM_LENGTH),
        description=(f"Virtual subject generated by `python -m pipeline.imu.virtual_wrist --seed {seed}`: one sensor on the "
                     "back of the right wrist (acc, gyro; no magnetometer), tasks rest, posture and drinking. Tremor at "
                     f"{tr.frequency_hz:g} Hz on {', '.join(tr.amplitudes)} at rest and in posture, off during movements "
                     f"(parameters and the per-window truth in {TRUTH_FILE})."),
    )  # fmt: skip


def generate_wrist_subject(out_dir: str | Path, seed: int, cfg: WristGeneratorConfig | None = None, name: str | None = None) -> SubjectSpec:
    """Write the subject (subject.yaml, one CSV per task, tremor.truth.yaml) to ``out_dir``,
    replacing it atomically. Returns the spec written."""
    cfg = cfg or WristGeneratorConfig()
    out_dir = Path(out_dir)
    rng = np.random.default_rng(seed)
    errors = draw_sensor_errors((WRIST_SENSOR,), cfg.noise, rng)[WRIST_SENSOR.id]
    heading = rng.uniform(0, 2 * np.pi)
    spec = subject_spec(name or out_dir.name, cfg, seed)
    takes = [simulate_take(task, take, segs, cfg, errors, heading + rng.normal(0, 0.2), rng) for task, take, segs in cfg.tasks]
    units = WRIST_SENSOR.units
    with atomic_dir(out_dir) as tmp:
        write_subject(spec, tmp / "subject.yaml")
        for tk in takes:
            cols = {"time": tk.t}
            for quantity, v in (("acc", tk.acc), ("gyr", tk.gyr)):
                v = v / UNIT_TO_SI[quantity][getattr(units, quantity)]
                cols.update({f"{WRIST_SENSOR.id}_{quantity}_{a}": v[:, i] for i, a in enumerate("xyz")})
            write_recording_csv(pd.DataFrame(cols), tmp / f"{tk.name}.csv")
        (tmp / TRUTH_FILE).write_text(yaml.safe_dump(tremor_truth(cfg, takes, seed), sort_keys=False, default_flow_style=None, width=100))
        fix_file_modes(tmp)
    return spec


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Generate a virtual wrist-sensor subject's raw recordings (seeded).")
    p.add_argument("--out", type=Path, required=True, help="output directory, e.g. raw/virtual_03")
    p.add_argument("--seed", type=int, default=3)
    args = p.parse_args(argv)
    spec = generate_wrist_subject(args.out, args.seed)
    print(f"wrote {len(WristGeneratorConfig().tasks)} recordings of virtual wrist subject '{spec.name}' to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
