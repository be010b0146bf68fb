"""Tremor identification on synthetic joint angles with known tremor."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tests.shipped import D_NOMINAL, I_NOMINAL, K_NOMINAL
from pipeline.config import from_conf
from pipeline.tremor.identify import RecordingAngles, TooShort, TremorIdentificationConfig, check_recording, identify, joint_torques
from pipeline.tremor.spectral import spectral_peak

RATE = 100.0
BODY = (I_NOMINAL, D_NOMINAL, K_NOMINAL)
CFG = from_conf(TremorIdentificationConfig, "tremor")  # conf/tremor as shipped


def recording(name: str, seconds: float, amplitudes_deg: dict[int, float], f: float = 5.7, harmonic: float = 0.25,
              seed: int = 0, noise_deg: float = 0.02) -> RecordingAngles:  # fmt: skip
    """Slow voluntary motion on every joint plus tremor (fundamental f, harmonic 2f) on some."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    q = 20 * np.sin(2 * np.pi * 0.2 * t)[:, None] * rng.uniform(0.2, 1.0, 5) + rng.normal(0, noise_deg, (len(t), 5))
    for j, a in amplitudes_deg.items():
        p1, p2 = rng.uniform(0, 2 * np.pi, 2)
        q[:, j] += a * (np.sin(2 * np.pi * f * t + p1) + harmonic * np.sin(4 * np.pi * f * t + p2))
    return RecordingAngles(name, "elbow_flexion", 1, RATE, q)


@pytest.fixture(scope="module")
def found():
    recs = [recording(f"r{i}", 8.0, {0: 1.2, 3: 3.0}, seed=i) for i in range(3)]
    return identify(recs, BODY, CFG)


def test_frequency_harmonic_amplitude_and_axes(found):
    assert found["axes"] == ["SFE", "EFE"] and found["case"] == "SFE-EFE"
    assert found["dominant_hz"] == pytest.approx(5.7, abs=0.05)
    for joint, amp in (("SFE", 1.2), ("EFE", 3.0)):
        e = found["joints"][joint]
        assert e["tremor"] and e["status"] == "tremor"
        assert e["amplitude_deg"] == pytest.approx(amp, rel=0.05)
        assert e["harmonic_hz"] == pytest.approx(11.4, abs=0.1)
        assert e["harmonic_ratio"] == pytest.approx(0.25, rel=0.15)


def test_joints_without_tremor_say_so(found):
    for joint in ("SAA", "SEIR", "FPS"):
        e = found["joints"][joint]
        assert not e["tremor"]
        assert e["status"].startswith("no tremor found")


def test_no_tremor_anywhere():
    out = identify([recording("r", 8.0, {})], BODY, CFG)
    assert out["axes"] == [] and out["case"] is None and out["dominant_hz"] is None
    assert all(e["status"].startswith("no tremor found") for e in out["joints"].values())


def test_torque_is_the_anatomy_model_on_the_motion():
    """A pure sine of amplitude a at f: |τ| of a diagonal model is a·|K − I·ω² + i·D·ω|."""
    t = np.arange(1000) / RATE
    a, f = np.deg2rad(2.0), 5.0
    q = np.zeros((len(t), 5))
    q[:, 3] = a * np.sin(2 * np.pi * f * t)
    diag = tuple(np.diag(np.diag(m)) for m in BODY)
    tau = joint_torques(q, RATE, *diag)
    w = 2 * np.pi * f
    expected = a * abs(K_NOMINAL[3, 3] - I_NOMINAL[3, 3] * w**2 + 1j * D_NOMINAL[3, 3] * w)
    assert np.abs(tau[50:-50, 3]).max() == pytest.approx(expected, rel=0.015)  # finite differences
    assert np.abs(tau[:, [0, 1, 2, 4]]).max() == 0.0


def test_torque_is_reported_per_joint(found):
    w = 2 * np.pi * 5.7
    efe = found["joints"]["EFE"]["torque_amplitude_nm"]
    # EFE's own inertia dominates at 5.7 Hz: the torque is close to I·ω²·a (+ the coupling from SFE)
    assert efe == pytest.approx(I_NOMINAL[3, 3] * w**2 * np.deg2rad(3.0), rel=0.35)


@pytest.mark.parametrize("depth", [0.0, 0.5])
def test_amplitude_modulation_shows_in_the_envelope(depth):
    t = np.arange(int(12 * RATE)) / RATE
    q = np.zeros((len(t), 5))
    q[:, 3] = 2.0 * (1 + depth * np.sin(2 * np.pi * 0.25 * t)) * np.sin(2 * np.pi * 5.0 * t)
    out = identify([RecordingAngles("m", "elbow_flexion", 1, RATE, q)], BODY, CFG)
    e = out["joints"]["EFE"]
    spread = e["amplitude_p90_deg"] / e["amplitude_p10_deg"]
    env = np.array(out["recordings"][0]["joints"]["EFE"]["envelope_deg"])[8:-8]  # 2 s from the ends
    if depth:
        assert spread > 1.5 and env.max() > 2.7 and env.min() < 1.3
    else:
        assert spread < 1.05 and np.allclose(env, 2.0, rtol=0.03)


def test_short_or_slow_recordings_are_refused():
    with pytest.raises(TooShort, match="at least 3 s"):
        check_recording(200, RATE, CFG)
    with pytest.raises(TooShort, match="sample rate"):
        check_recording(10_000, 5.0, CFG)
    check_recording(300, RATE, CFG)


def test_config_problems():
    assert replace(CFG, band_hz=[13.0, 3.0]).problems()
    assert replace(CFG, active_fraction=1.5).problems()
    assert not CFG.problems()


def test_a_spectrum_falling_from_the_band_edge_peaks_inside_the_band():
    f = np.arange(0, 20, 0.02)
    p = 1.0 / (1.0 + f) ** 4  # largest at the band's low edge, rising further below it
    freq, _ = spectral_peak(f, p, 3.0, 13.0)
    assert 3.0 <= freq <= 3.02


@pytest.mark.parametrize("f, depth", [(5.0, 0.5), (3.5, 0.6)])
def test_amplitude_is_unbiased_on_generated_subjects_at_deep_modulation(f, depth):
    """virtual_subject's tremor on its movements (truth angles at 100 Hz): the amplitude is A_j times
    the mean modulation where the tremor is on (tremor.truth.yaml's amplitude_deg), within 5 %."""
    from pipeline.imu import virtual_subject as vs
    from pipeline.imu.formats import MOVEMENTS

    tremor = vs.VirtualTremor(frequency_hz=f, modulation_depth=depth)
    rng = np.random.default_rng(7)
    recs, on = [], []
    for movement in MOVEMENTS:
        plan = vs.plan_movement(movement, rng)
        t = np.arange(int(round(plan.duration_s * RATE))) / RATE
        e = vs.motion_envelope(plan, t)
        dq, mod = vs.tremor_angles_deg(tremor, vs.draw_tremor(rng), e, t)
        recs.append(RecordingAngles(movement, movement, 1, RATE, vs.joint_angles_deg(plan, t) + dq))
        on.append(mod[e >= 1 - 1e-9])
    out = identify(recs, BODY, CFG)
    for joint, peak in tremor.amplitudes.items():
        assert out["joints"][joint]["amplitude_deg"] == pytest.approx(peak * np.concatenate(on).mean(), rel=0.05), joint
