"""sim.tremor.source patient: episodes drawn around a subject's identified tremor, case auto."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pipeline.arm import JOINTS
from pipeline.sim.randomisation import RandomisationConfig, patient_ranges
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.tremor import (
    MAX_TREMOR_TORQUE,
    PatientSpread,
    TremorConfig,
    load_patient_tremor,
    patient_tremor,
    resolve_case,
)
from pipeline.sim.vector_env import make_vector_env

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
        load_patient_tremor(TremorConfig(source="patient", patient="calm", patient_dir=str(tremor_dir)))
    with pytest.raises(ValueError, match="nobody.json: not found"):
        load_patient_tremor(TremorConfig(source="patient", patient="nobody", patient_dir=str(tremor_dir)))


def test_generic_source_reads_no_file():
    assert load_patient_tremor(TremorConfig(patient="nobody")) is None


def test_config_is_checked():
    with pytest.raises(ValueError, match="source"):
        TremorConfig(source="mine")
    with pytest.raises(ValueError, match="names no subject"):
        TremorConfig(source="patient")
    with pytest.raises(ValueError, match="test_source"):
        TremorConfig(test_source="x")
    assert TremorConfig(source="generic", test_source="patient", patient="p").source_for("test") == "patient"
    assert TremorConfig(source="generic", test_source="patient", patient="p").source_for("train") == "generic"


def test_ranges_are_centred_on_the_patient_and_test_is_wider():
    p = patient_tremor(DOC)
    base = RandomisationConfig()
    train = patient_ranges(base.train, p, PatientSpread())
    test = patient_ranges(base.test, p, TremorConfig().patient_test)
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
    spread = TremorConfig().patient_train if ranges == "train" else TremorConfig().patient_test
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
