"""Tremor from one wrist sensor (pipeline/tremor/wrist.py) on synthetic arrays, the virtual wrist
subject and, where ../shared is present, the healthy tremorwear recording."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml

from pipeline.config import ROOT, from_conf
from pipeline.errors import DataError
from pipeline.imu import virtual_wrist as vw
from pipeline.imu.ingest import IngestConfig, ingest_subject
from pipeline.tremor.identify import TremorIdentificationConfig
from pipeline.tremor.sensors import wrist_recordings
from pipeline.tremor.wrist import WristRecording, analyse_recording, wrist_document
from tests.imu.test_import import _tremorwear_subject

RATE = 100.0
CFG = from_conf(TremorIdentificationConfig, "tremor")  # conf/tremor as shipped
INGEST = from_conf(IngestConfig, "ingest")  # conf/ingest as shipped
SHIPPED = ROOT / "raw" / "virtual_03"


def wrist(seconds: float, gyr_deg_s, acc=None, name: str = "r", rate: float = RATE, seed: int = 0) -> WristRecording:
    """A recording from ``gyr_deg_s(t)`` [N, 3] (deg/s) plus 0.2 deg/s of noise."""
    t = np.arange(int(seconds * rate)) / rate
    g = gyr_deg_s(t) + np.random.default_rng(seed).normal(0, 0.2, (len(t), 3))
    return WristRecording(name, t, np.deg2rad(g), None if acc is None else acc(t), rate, source=f"{name}.csv")


def swing(f: float, amp_deg_s: float, depth: float = 0.0, axis=(1.0, 0.0, 0.0), fm: float = 0.25):
    """A rotation about a fixed ``axis`` swinging about zero at ``f`` Hz (rate amplitude
    ``amp_deg_s``), amplitude-modulated at ``fm`` Hz with ``depth``."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    return lambda t: (amp_deg_s * (1 + depth * np.sin(2 * np.pi * fm * t)) * np.sin(2 * np.pi * f * t))[:, None] * u


def test_a_rotation_swinging_about_zero_is_found_at_its_frequency_not_twice_it():
    rec = wrist(16.0, swing(5.0, 60.0, axis=(0.3, 1.0, -0.2)))
    magnitude = np.linalg.norm(np.rad2deg(rec.gyr_rad_s), axis=1)
    f = np.fft.rfftfreq(len(magnitude), 1 / RATE)
    spec = np.abs(np.fft.rfft(magnitude - magnitude.mean()))
    assert f[np.argmax(spec)] == pytest.approx(10.0, abs=0.1)  # the magnitude doubles it
    doc = wrist_document("s", [rec], CFG)
    assert doc["tremor"] and doc["frequency_hz"] == pytest.approx(5.0, abs=0.05)
    assert all(w["dominant_hz"] == pytest.approx(5.0, abs=0.05) for w in doc["recordings"][0]["windows"])
    assert doc["principal_axis"] == pytest.approx(list(np.array([0.3, 1.0, -0.2]) / np.linalg.norm([0.3, 1.0, -0.2])), abs=0.01)


@pytest.mark.parametrize("f, depth", [(5.0, 0.5), (3.5, 0.6), (8.0, 0.3)])
def test_amplitude_is_the_mean_envelope_at_any_modulation_depth(f, depth):
    rec = wrist(24.0, swing(f, 40.0, depth))
    doc = wrist_document("s", [rec], CFG)
    assert doc["amplitude_deg_s"]["mean"] == pytest.approx(40.0, rel=0.03)  # mean of 40·(1 + d·sin): 40
    assert doc["amplitude_deg"]["mean"] == pytest.approx(40.0 / (2 * np.pi * f), rel=0.03)
    assert doc["modulation_depth"] == pytest.approx(depth, abs=0.05)
    assert doc["modulation_hz"] == pytest.approx(0.25, abs=0.05)


def test_harmonic_ratio_in_rate_and_angle():
    def gyr(t):
        return (50 * np.sin(2 * np.pi * 5 * t) + 10 * np.sin(2 * np.pi * 10 * t))[:, None] * np.array([0.0, 1.0, 0.0])

    doc = wrist_document("s", [wrist(16.0, gyr)], CFG)
    assert doc["harmonic_hz"] == pytest.approx(10.0, abs=0.05)
    assert doc["harmonic_ratio_rate"] == pytest.approx(0.2, rel=0.05)
    assert doc["harmonic_ratio_angle"] == pytest.approx(0.1, rel=0.05)  # the angle's harmonic: rate / (2π·2f)


def voluntary(t, start: float, end: float, amp_deg_s: float = 80.0, f: float = 1.0):
    """A 1 Hz voluntary movement between ``start`` and ``end`` s (deg/s, about z)."""
    on = (t >= start) & (t < end)
    return (amp_deg_s * np.sin(2 * np.pi * f * t) * on)[:, None] * np.array([0.0, 0.0, 1.0])


def test_rest_from_the_gyro_alone():
    rec = wrist(16.0, lambda t: swing(5.0, 40.0)(t) + voluntary(t, 4.0, 8.0))
    windows = analyse_recording(rec, CFG).windows
    assert [w.at_rest for w in windows] == [True, False, True, True]
    assert all(w.tilt_deg is None for w in windows)
    assert [w.tremor for w in windows] == [True, True, True, True]  # the tremor is seen while moving too
    doc = wrist_document("s", [rec], CFG)
    assert doc["windows_rest_tremor"] == 3 and doc["rest_tremor_share"] == 1.0


def tilting(t, start: float, end: float, degrees: float = 40.0):
    """Gravity (m/s², sensor frame) turning by ``degrees`` about x between ``start`` and ``end`` s:
    a slow movement (minimum jerk) whose rate stays below the gyro's rest band."""
    s = np.clip((t - start) / (end - start), 0, 1)
    a = np.deg2rad(degrees) * s**3 * (10 - 15 * s + 6 * s**2)
    return 9.81 * np.stack([np.zeros_like(a), np.sin(a), np.cos(a)], axis=1)


def test_the_gravity_cue_finds_a_slow_movement_that_the_gyro_band_misses():
    def slow_rate(t):  # the same 40° turn in the gyro: below 0.5 Hz, under the rest band's threshold
        s = np.clip((t - 4.0) / 4.0, 0, 1)
        return (40.0 / 4.0 * 30 * s**2 * (1 - s) ** 2)[:, None] * np.array([1.0, 0.0, 0.0])

    with_acc = wrist(16.0, slow_rate, acc=lambda t: tilting(t, 4.0, 8.0))
    gyro_only = replace(with_acc, acc_m_s2=None)
    a, b = analyse_recording(with_acc, CFG).windows, analyse_recording(gyro_only, CFG).windows
    assert [w.at_rest for w in a] == [True, False, True, True]
    assert [w.at_rest for w in b] == [True, True, True, True]
    assert a[1].tilt_deg > CFG.wrist.rest_max_tilt_deg > a[0].tilt_deg


def test_physiological_tremor_is_not_pathological():
    """Small 8–12 Hz tremor (the healthy hand's, ≈ 1–2 deg/s): no tremor found, and why."""
    def physiological(t):
        return (1.5 * np.sin(2 * np.pi * 10.5 * t) + 0.8 * np.sin(2 * np.pi * 9.1 * t))[:, None] * np.array([0.6, 0.8, 0.0])

    doc = wrist_document("healthy", [wrist(20.0, physiological)], CFG)
    assert not doc["tremor"] and doc["windows_tremor"] == 0
    assert doc["status"].startswith("no tremor found: amplitude")
    assert doc["frequency_hz"] == pytest.approx(10.5, abs=0.2)  # still reported: the largest component
    assert doc["harmonic_hz"] is None and doc["modulation_hz"] is None


def test_a_voluntary_movement_falling_into_the_band_is_not_a_tremor_peak():
    rec = wrist(8.0, lambda t: voluntary(t, 0.0, 8.0, amp_deg_s=300.0, f=2.2))
    assert not any(w.tremor for w in analyse_recording(rec, CFG).windows)


@pytest.mark.parametrize("kw, match", [
    ({"seconds": 3.0}, "3.00 s long, the wrist tremor identification needs at least 4 s"),
    ({"seconds": 20.0, "rate": 20.0}, "sample rate 20 Hz is too low for the tremor band"),
])  # fmt: skip
def test_too_short_or_too_slow_input_is_refused_naming_the_file(kw, match):
    rec = wrist(gyr_deg_s=swing(5.0, 40.0), name="short_one", **kw)
    with pytest.raises(DataError, match=match) as exc:
        wrist_document("s", [rec], CFG)
    assert str(exc.value).startswith("short_one.csv: ")


def test_malformed_input_is_refused_naming_the_file():
    rec = wrist(8.0, swing(5.0, 40.0), name="bad")
    rec.gyr_rad_s[100, 1] = np.nan
    with pytest.raises(DataError, match=r"^bad.csv: gyro is NaN or infinite at sample 100"):
        analyse_recording(rec, CFG)
    with pytest.raises(DataError, match="acc shape"):
        analyse_recording(replace(rec, acc_m_s2=np.zeros((5, 3))), CFG)


def test_config_problems():
    assert replace(CFG, wrist=replace(CFG.wrist, window_s=0.0)).problems()
    assert replace(CFG, wrist=replace(CFG.wrist, rest_band_hz=[3.0, 0.5])).problems()
    assert not CFG.problems()


# --- the shipped virtual wrist subject ---------------------------------------------------------


def read_shipped() -> list[WristRecording]:
    """raw/virtual_03 as the tremor stage reads it: ingest, then the wrist sensor's series."""
    table, meta = ingest_subject(SHIPPED, INGEST)
    return wrist_recordings(table, meta, "wrist", {}, SHIPPED)


def test_committed_wrist_subject_is_the_generator_output_for_seed_3(tmp_path):
    out = tmp_path / "virtual_03"
    vw.generate_wrist_subject(out, seed=3)
    shipped = sorted(p.name for p in SHIPPED.iterdir())
    assert sorted(p.name for p in out.iterdir()) == shipped
    assert shipped == ["drinking.csv", "posture.csv", "rest_1.csv", "rest_2.csv", "subject.yaml", "tremor.truth.yaml"]
    for name in shipped:
        assert (out / name).read_bytes() == (SHIPPED / name).read_bytes(), f"raw/virtual_03/{name} is stale: regenerate"


def test_wrist_truth_states_windows_and_amplitude():
    truth = yaml.safe_load((SHIPPED / vw.TRUTH_FILE).read_text())
    peak = np.hypot(*truth["joint_peak_amplitude_deg"].values())
    assert truth["peak_amplitude_deg"] == pytest.approx(peak, abs=1e-4)
    assert 0.95 * peak < truth["amplitude_deg"] < 1.05 * peak
    assert truth["amplitude_deg_s"] == pytest.approx(2 * np.pi * truth["frequency_hz"] * truth["amplitude_deg"], rel=1e-3)
    for name, rec in truth["recordings"].items():
        n = int(rec["duration_s"] / truth["window_s"])
        assert len(rec["windows"]["at_rest"]) == len(rec["windows"]["tremor"]) == n, name
        assert not any(t and not r for r, t in zip(rec["windows"]["at_rest"], rec["windows"]["tremor"])), name  # no tremor while moving


def test_virtual_wrist_windows_match_the_truth_with_and_without_the_gravity_cue():
    truth = yaml.safe_load((SHIPPED / vw.TRUTH_FILE).read_text())["recordings"]
    recs = read_shipped()
    for rs in (recs, [replace(r, acc_m_s2=None) for r in recs]):
        doc = wrist_document("virtual_03", rs, CFG)
        for r in doc["recordings"]:
            tw = truth[r["recording"]]["windows"]
            assert [w["at_rest"] for w in r["windows"]] == tw["at_rest"], r["recording"]
            assert [w["tremor"] for w in r["windows"]] == tw["tremor"], r["recording"]


def test_healthy_tremorwear_recording_has_no_tremor(tmp_path):
    d = _tremorwear_subject(tmp_path / "H1", ["H1_resting.txt"])
    table, meta = ingest_subject(d, INGEST)
    doc = wrist_document("H1", wrist_recordings(table, meta, "wrist", {}, d), CFG)
    assert not doc["tremor"] and doc["status"].startswith("no tremor found")
    assert doc["windows_at_rest"] == doc["windows_total"] == 5
