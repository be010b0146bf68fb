"""sim.tremor.source patient: episodes drawn around a subject's identified tremor, case auto."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy import signal

from pipeline.arm import JOINTS
from pipeline.config import from_conf
from pipeline.sim.kinematics import forward_kinematics
from pipeline.sim.physics import PhysicsConfig
from pipeline.sim.randomisation import RandomisationConfig, patient_ranges, sample_episode_params
from pipeline.sim.references import load_references, make_reference_parquet
from tests.shipped import MAX_TREMOR_TORQUE, PHYSICS, shipped_config
from tests.shipped import NOMINAL as NOMINAL_BODY
from pipeline.sim.tremor import (
    WRIST_SCHEMA,
    PatientSpread,
    TremorConfig,
    TremorGenerator,
    TremorParams,
    WristRate,
    axis_mask,
    load_patient_tremor,
    patient_tremor,
    resolve_case,
)
from pipeline.sim.vector_env import make_vector_env
from pipeline.sim.wrist_rate import SEGMENT_BODY, free_arm_sensor, place_wrist_tremor, rate_gains, segment_rate
from pipeline.tremor.identify import TremorIdentificationConfig
from pipeline.tremor.wrist import SCHEMA, WristRecording, wrist_document

DOC = {  # the parts of a tremor stage document (docs/tremor.md) the simulation reads
    "subject": "p1",
    "axes": ["SFE", "EFE"],
    "dominant_hz": 5.4,
    "joints": {
        "SFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.3, "torque_peak_nm": 6.0},
        "SAA": {"harmonic_hz": None, "torque_harmonic_ratio": None, "torque_peak_nm": 0.1},
        "EFE": {"harmonic_hz": 10.8, "torque_harmonic_ratio": 0.5, "torque_peak_nm": 2.0},
    },
}


@pytest.fixture()
def tremor_dir(tmp_path):
    (tmp_path / "p1.json").write_text(json.dumps(DOC))
    (tmp_path / "calm.json").write_text(json.dumps({**DOC, "subject": "calm", "axes": []}))
    return tmp_path


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    return load_references([make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(200,))])


def test_patient_tremor_from_the_document():
    p = patient_tremor(DOC)
    assert p.axes == ("SFE", "EFE") and p.case == "SFE-EFE"
    assert p.frequency_hz == 5.4 and p.harmonic_hz == pytest.approx(10.8) and p.harmonic_ratio == pytest.approx(0.4)
    scale = p.axis_scale(MAX_TREMOR_TORQUE)
    assert scale[JOINTS.index("SFE")] == pytest.approx(0.6) and scale[JOINTS.index("EFE")] == pytest.approx(0.4)
    assert scale[JOINTS.index("SAA")] == 1.0


def test_a_subject_without_tremor_cannot_be_simulated(tremor_dir):
    with pytest.raises(ValueError, match="calm.json: no tremor found"):
        load_patient_tremor(shipped_config(TremorConfig, source="patient", patient="calm", patient_dir=str(tremor_dir)))
    with pytest.raises(ValueError, match="nobody.json: not found"):
        load_patient_tremor(shipped_config(TremorConfig, source="patient", patient="nobody", patient_dir=str(tremor_dir)))


def test_generic_source_reads_no_file():
    assert load_patient_tremor(shipped_config(TremorConfig, patient="nobody")) is None


def test_config_is_checked():
    with pytest.raises(ValueError, match="source"):
        shipped_config(TremorConfig, source="mine")
    with pytest.raises(ValueError, match="names no subject"):
        shipped_config(TremorConfig, source="patient")
    with pytest.raises(ValueError, match="test_source"):
        shipped_config(TremorConfig, test_source="x")
    assert shipped_config(TremorConfig, source="generic", test_source="patient", patient="p").source_for("test") == "patient"
    assert shipped_config(TremorConfig, source="generic", test_source="patient", patient="p").source_for("train") == "generic"


def test_ranges_are_centred_on_the_patient_and_test_is_wider():
    p = patient_tremor(DOC)
    base = shipped_config(RandomisationConfig)
    train = patient_ranges(base.train, p, PHYSICS.tremor.patient_train)
    test = patient_ranges(base.test, p, shipped_config(TremorConfig).patient_test)
    assert train.f1 == pytest.approx([5.15, 5.65]) and train.f2 == pytest.approx([10.3, 11.3])
    assert np.mean(train.a2_db) == pytest.approx(20 * np.log10(0.4))
    assert train.anatomy_scale == base.train.anatomy_scale
    for name in ("f1", "f2", "amplitude", "a2_db"):
        lo, hi = getattr(train, name)
        tlo, thi = getattr(test, name)
        assert tlo < lo and thi > hi, name


def test_auto_case_is_the_identified_axes():
    assert resolve_case("auto", patient_tremor(DOC)) == "SFE-EFE"
    assert resolve_case("SAA", patient_tremor(DOC)) == "SAA"
    with pytest.raises(ValueError, match="auto"):
        resolve_case("auto", None)


def _sim(tremor_dir, **tremor):
    return {"tremor": {"patient": "p1", "patient_dir": str(tremor_dir), **tremor}}


def _tremor_torques(env, episodes=6):
    out = []
    for k in range(episodes):
        env.reset(seed=k)
        out.append(env.plant.tremor_seq.copy())
    return np.concatenate(out)  # [episodes × n, T, 7]


@pytest.mark.parametrize("ranges", ["train", "test"])
def test_environment_draws_the_patients_tremor(refs, tremor_dir, ranges):
    env = make_vector_env(refs, _sim(tremor_dir, source="patient"), 4, ranges=ranges, case="auto")
    assert env.case == "SFE-EFE"
    assert env.tremor_mask.tolist() == [j in ("SFE", "EFE") for j in JOINTS]
    tau = _tremor_torques(env)
    spread = shipped_config(TremorConfig).patient_train if ranges == "train" else shipped_config(TremorConfig).patient_test
    for axis, peak in (("SFE", 6.0), ("EFE", 2.0)):
        peaks = np.abs(tau[:, :, JOINTS.index(axis)]).max(axis=1)
        assert (peaks >= spread.amplitude[0] * peak - 1e-9).all() and (peaks <= spread.amplitude[1] * peak + 1e-9).all()
        x = tau[:, :199, JOINTS.index(axis)]
        spectrum = np.abs(np.fft.rfft(x * np.hanning(x.shape[1]), n=8192, axis=1)) ** 2
        f = np.fft.rfftfreq(8192, env.dt)
        dominant = f[np.argmax(spectrum[:, f < 8.0], axis=1)]
        assert (np.abs(dominant - 5.4) <= spread.frequency_hz + 0.1).all(), dominant
    assert np.abs(tau[:, :, JOINTS.index("SAA")]).max() == 0.0


def test_generic_training_can_be_evaluated_on_the_patient(refs, tremor_dir):
    """The comparison's baseline: generic ranges for training, the patient's for the test ranges."""
    sim = _sim(tremor_dir, source="generic", test_source="patient")
    train = make_vector_env(refs, sim, 4, ranges="train", case="auto")
    test = make_vector_env(refs, sim, 4, ranges="test", case="auto")
    assert train.case == test.case == "SFE-EFE"
    sfe = JOINTS.index("SFE")
    train_peaks = np.abs(_tremor_torques(train)[:, :, sfe]).max(axis=1) / MAX_TREMOR_TORQUE[sfe]
    test_peaks = np.abs(_tremor_torques(test)[:, :, sfe]).max(axis=1)
    assert train_peaks.min() >= 0.1 - 1e-9 and train_peaks.max() <= 1.0 + 1e-9  # generic amplitude range
    assert (np.abs(test_peaks - 6.0) <= 0.5 * 6.0 + 1e-9).all()  # the patient's test amplitude range
    assert not np.allclose(np.sort(train_peaks * MAX_TREMOR_TORQUE[sfe]), np.sort(test_peaks))


# --- a wrist-only patient (schema tremor-wrist/1) ------------------------------------------------

WRIST_DOC = {  # the parts of a wrist-path document the simulation reads (docs/tremor.md)
    "schema": "tremor-wrist/1", "subject": "w1", "sensor": {"id": "imu1", "segment": "wrist"}, "tremor": True,
    "status": "tremor", "frequency_hz": 5.0, "harmonic_hz": 10.0, "harmonic_ratio_rate": 0.3,
    "amplitude_deg_s": {"mean": 66.0, "p10": 48.0, "p50": 65.5, "p90": 86.7}, "modulation_depth": 0.33, "modulation_hz": 0.2,
}
NOMINAL = {"frequency_hz": 0.0, "amplitude": [1.0, 1.0], "harmonic_db": 0.0, "modulation_depth": 0.0, "modulation_hz": 0.0}


def test_the_schema_is_the_tremor_stages():
    assert WRIST_SCHEMA == SCHEMA == WRIST_DOC["schema"]


def test_a_wrist_patient_from_the_document():
    p = patient_tremor(WRIST_DOC)
    assert p.axes == () and p.wrist == WristRate("wrist", 66.0, 0.3) and p.normalise == "fundamental"
    assert (p.frequency_hz, p.harmonic_hz, p.modulation_depth, p.modulation_hz) == (5.0, 10.0, 0.33, 0.2)
    assert patient_tremor(WRIST_DOC, axes="SFE-EFE").axes == ("SFE", "EFE")
    unmodulated = patient_tremor({**WRIST_DOC, "modulation_hz": None, "harmonic_hz": None, "harmonic_ratio_rate": None})
    assert unmodulated.modulation_depth == 0.0 and unmodulated.harmonic_hz == 10.0 and unmodulated.wrist.harmonic_ratio_rate is None
    with pytest.raises(ValueError, match="w.json: no tremor found: amplitude .* nothing to simulate"):
        patient_tremor({**WRIST_DOC, "tremor": False, "status": "no tremor found: amplitude 0.02 deg < 0.4 deg"}, "w.json")


def test_auto_case_of_a_wrist_patient_is_patient_axes_else_the_environments():
    assert resolve_case("auto", patient_tremor(WRIST_DOC), "EFE") == "EFE"
    assert resolve_case("auto", patient_tremor(WRIST_DOC, axes="SFE-EFE"), "EFE") == "SFE-EFE"
    assert resolve_case("SAA", patient_tremor(WRIST_DOC), "EFE") == "SAA"
    with pytest.raises(ValueError, match="unknown tremor axes"):
        shipped_config(TremorConfig, patient_axes="ELBOW")


def test_segment_rate_is_the_derivative_of_the_segments_orientation():
    rng = np.random.default_rng(0)
    q, qd, h = rng.uniform(-0.8, 0.8, (5, 7)), rng.normal(0, 1.0, (5, 7)), 1e-6
    for segment, body in SEGMENT_BODY.items():
        r0, r1 = (forward_kinematics(q + s * qd * h).rotation[:, body] for s in (-1, 1))
        w = (r1 - r0) / (2 * h) @ forward_kinematics(q).rotation[:, body].transpose(0, 2, 1)  # Ṙ·Rᵀ = [ω]×
        omega = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], axis=1)
        assert segment_rate(q, qd, segment) == pytest.approx(omega, abs=1e-6)
        assert np.linalg.norm(segment_rate(q, qd, segment, sensor_frame=True), axis=1) == pytest.approx(np.linalg.norm(omega, axis=1))
    assert np.abs(segment_rate(q, qd * (np.arange(7) >= 5), "wrist")).max() == 0.0  # the wrist joints do not turn a wrist band


def _wrist_env(tmp_path, refs, doc, case="auto", axes="", n=4, **tremor):
    (tmp_path / f"{doc['subject']}.json").write_text(json.dumps(doc))
    one = [1.0, 1.0]
    sim = {"tremor": {"source": "patient", "patient": doc["subject"], "patient_dir": str(tmp_path), "patient_axes": axes,
                      "patient_train": NOMINAL, **tremor},
           "randomisation": {"train": {"anatomy_scale": one, "precision": one, "shift": [0.0, 0.0]}}}  # fmt: skip
    return make_vector_env(refs, sim, n, case=case, assignment="fixed")


def _simulated_sensor(env, segment: str) -> list[WristRecording]:
    t, rate = free_arm_sensor(env, segment)
    return [WristRecording(f"e{i}", t, rate[i], None, 1.0 / env.dt) for i in range(env.num_envs)]


@pytest.fixture(scope="module")
def long_refs(tmp_path_factory):
    return load_references([make_reference_parquet(tmp_path_factory.mktemp("ref"), takes=1, n_steps=(1200,))])


@pytest.mark.parametrize("segment, case, doc", [
    ("wrist", "EFE", {}),
    ("wrist", "FPS", {"frequency_hz": 6.5, "harmonic_hz": 13.0, "amplitude_deg_s": {"mean": 40.0}, "modulation_depth": 0.5, "modulation_hz": 0.3}),
    ("hand", "EFE", {"frequency_hz": 4.2, "harmonic_hz": 8.4, "harmonic_ratio_rate": 0.15, "modulation_hz": None}),
])
def test_the_simulated_sensor_shows_the_recorded_wrist_tremor(tmp_path, long_refs, segment, case, doc):
    """The torque placed on one axis gives the simulated sensor (the free arm, its kinematics at the
    pose it plays) the recorded rate: the wrist path, run on it, reads the patient's figures back."""
    doc = {**WRIST_DOC, "sensor": {"segment": segment}, **doc}
    env = _wrist_env(tmp_path, long_refs, doc, case="auto", axes=case)
    assert env.case == case and env.tremor.normalise == "fundamental"
    sim = wrist_document("sim", _simulated_sensor(env, segment), from_conf(TremorIdentificationConfig, "tremor"))
    assert sim["tremor"] and sim["windows_tremor"] == sim["windows_total"]
    assert sim["frequency_hz"] == pytest.approx(doc["frequency_hz"], abs=0.05)
    assert sim["amplitude_deg_s"]["mean"] == pytest.approx(doc["amplitude_deg_s"]["mean"], rel=0.02)  # measured −1.1…−0.5 %
    assert sim["harmonic_ratio_rate"] == pytest.approx(doc["harmonic_ratio_rate"], rel=0.1)
    if doc["modulation_hz"]:
        assert sim["modulation_depth"] == pytest.approx(doc["modulation_depth"], abs=0.05)
        assert sim["modulation_hz"] == pytest.approx(doc["modulation_hz"], abs=0.03)
    else:  # unmodulated: what is left is the pose's (the kinematics) and the windows' spread
        assert env.ranges.modulation_depth == [0.0, 0.0] and sim["modulation_depth"] < 0.1


def test_several_axes_share_the_recorded_rate_in_mean_square(long_refs):
    mask = axis_mask("SFE-EFE")
    anatomy = shipped_config(PhysicsConfig).anatomy.matrices()
    poses = np.concatenate([r.q_ref for r in long_refs])
    placed = place_wrist_tremor(patient_tremor(WRIST_DOC), mask, anatomy, poses, 0.025)
    gains = rate_gains(5.0, anatomy, poses, "wrist", 0.025)
    shares = [(placed.torque_nm[a] * gains[JOINTS.index(a)]) ** 2 for a in ("SFE", "EFE")]
    assert shares == pytest.approx([np.deg2rad(66.0) ** 2 / 2] * 2)
    assert placed.axes == ("SFE", "EFE") and placed.axis_scale(MAX_TREMOR_TORQUE)[JOINTS.index("SAA")] == 1.0
    with pytest.raises(ValueError, match="not a wrist patient"):
        place_wrist_tremor(patient_tremor(DOC), mask, anatomy, poses, 0.025)


def test_the_episodes_draw_the_modulation_around_the_patients(tmp_path, long_refs):
    for ranges, spread in (("train", shipped_config(TremorConfig).patient_train), ("test", shipped_config(TremorConfig).patient_test)):
        (tmp_path / "w1.json").write_text(json.dumps(WRIST_DOC))
        env = make_vector_env(long_refs, {"tremor": {"source": "patient", "patient": "w1", "patient_dir": str(tmp_path)}},
                              4, ranges=ranges, case="auto")  # fmt: skip
        assert env.ranges.modulation_depth == pytest.approx([0.33 - spread.modulation_depth, 0.33 + spread.modulation_depth])
        assert env.ranges.modulation_hz == pytest.approx([0.2 - spread.modulation_hz, 0.2 + spread.modulation_hz])
        depths = [sample_episode_params(np.random.default_rng(k), env.ranges, 7, NOMINAL_BODY).tremor.modulation_depth for k in range(20)]
        assert min(depths) >= env.ranges.modulation_depth[0] and max(depths) <= env.ranges.modulation_depth[1] and np.std(depths) > 0


def test_modulation_is_drawn_after_everything_else_and_only_where_the_ranges_modulate():
    plain = shipped_config(RandomisationConfig).train
    modulated = dataclasses.replace(plain, modulation_depth=[0.2, 0.4], modulation_hz=[0.1, 0.3])
    a, b = (sample_episode_params(np.random.default_rng(7), r, 7, NOMINAL_BODY) for r in (plain, modulated))
    assert a.tremor.modulation_depth == 0.0 and 0.2 <= b.tremor.modulation_depth <= 0.4 and 0.1 <= b.tremor.modulation_hz <= 0.3
    for name in ("f1", "f2", "amplitude", "a1_db", "a2_db", "phase1", "phase2"):
        assert np.array_equal(getattr(a.tremor, name), getattr(b.tremor, name)), name
    assert np.array_equal(a.shifts, b.shifts) and np.array_equal(a.inertia, b.inertia)


def test_the_fundamental_normalisation_sets_the_fundamentals_torque():
    gen = TremorGenerator(shipped_config(TremorConfig, noise_std=0.0), np.full(7, 0.4), normalise="fundamental")
    params = TremorParams(5.0, 10.0, 0.5, np.full(7, -3.0), np.full(7, -12.0), np.zeros(7), np.zeros(7))
    tau = gen.episode(np.random.default_rng(0), 1600, 0.025, axis_mask("EFE"), params)
    x = tau[:, JOINTS.index("EFE")]
    spectrum = 2 * np.abs(np.fft.rfft(x)) / len(x)  # 40 s: 5 and 10 Hz on the grid
    assert spectrum[200] == pytest.approx(0.5 * 5.0 * 0.4) and spectrum[400] == pytest.approx(0.5 * 5.0 * 0.4 * 10 ** (-9 / 20))
    modulated = dataclasses.replace(params, modulation_depth=0.3, modulation_hz=0.25)
    env = np.abs(signal.hilbert(gen.episode(np.random.default_rng(0), 1600, 0.025, axis_mask("EFE"), modulated)[:, 3]))
    assert env[200:-200].max() == pytest.approx(1.3 * 1.0 * (1 + 10 ** (-9 / 20)), rel=0.05)
    with pytest.raises(ValueError, match="normalisation"):
        TremorGenerator(PHYSICS.tremor, normalise="rms")
