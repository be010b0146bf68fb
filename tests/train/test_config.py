"""The train section is typed once with the sections a run reads; unknown keys are rejected; train.subjects auto resolves per patient."""

import pandas as pd
import pytest

from pipeline.config import compose, typed
from pipeline.errors import ConfigError, DataError
from pipeline.sim.references import ANGLE_COLUMNS, KEY_COLUMNS, make_reference_parquet
from pipeline.train.config import TrainConfig, reference_files, train_config, training_params, training_subjects


def test_unknown_train_key_is_rejected_with_its_name():
    with pytest.raises(ConfigError, match="stepz"):
        typed(TrainConfig, {"stepz": 10}, "params.yaml", "train")


def test_training_params_type_every_section_a_run_reads():
    p = training_params(compose(["agent=td7"]), "x.yaml")
    assert p.agent.zs_dim == 256 and p.sim.env.tremor_axes == "EFE" and p.train.seeds == [0, 1, 2]
    assert p.data_subjects == compose()["data"]["subjects"] and p.source == "x.yaml"
    params = compose()
    del params["sim"]["env"]["reward"]["relative"]["w_drift"]
    with pytest.raises(ConfigError, match="x.yaml: missing configuration key 'sim.env.reward.relative.w_drift'"):
        training_params(params, "x.yaml")


def test_experiment_paper_is_the_papers_budget():
    params = compose(["experiment=paper_full"])
    cfg = typed(TrainConfig, params["train"])
    assert cfg.steps == 6_000_000 and cfg.num_envs == 8


def _subjects_params(tmp_path, subjects, data, tremor=None):
    params = compose()
    params["data"]["subjects"] = data
    params["train"].update(subjects=subjects, reference_dir=str(tmp_path))
    params["sim"]["tremor"].update(tremor or {})
    return params


def _patient_tables(tmp_path):
    make_reference_parquet(tmp_path, subject="arm", takes=1, n_steps=(60,))
    pd.DataFrame(columns=[*KEY_COLUMNS, *ANGLE_COLUMNS]).to_parquet(tmp_path / "wrist.parquet")  # no arm sensors


@pytest.mark.parametrize("patient, data, expected", [
    ("arm", ["arm", "virtual_01"], ["arm"]),  # arm sensors: the patient's own movements
    ("wrist", ["wrist", "virtual_01"], ["virtual_01"]),  # wrist only: the fallback set
    ("wrist", ["wrist", "virtual_01", "endrei2025"], ["endrei2025"]),  # the paper's recordings where imported
    ("", ["virtual_01"], ["virtual_01"]),  # no patient's tremor
])
def test_auto_subjects_resolve_per_patient(tmp_path, patient, data, expected):
    _patient_tables(tmp_path)
    tremor = {"source": "patient", "patient": patient} if patient else {}
    params = _subjects_params(tmp_path, "auto", data, tremor)
    p = training_params(params)
    assert training_subjects(p, tmp_path.parent) == expected
    assert reference_files(p) == [tmp_path / f"{s}.parquet" for s in expected]


def test_listed_subjects_are_taken_as_they_are(tmp_path):
    params = _subjects_params(tmp_path, [], ["a", "b"])
    assert training_subjects(training_params(params)) == ["a", "b"]
    params = _subjects_params(tmp_path, ["b"], ["a", "b"])
    assert training_subjects(training_params(params)) == ["b"]


def test_auto_subjects_without_a_fallback_or_the_patients_table_are_refused(tmp_path):
    _patient_tables(tmp_path)
    params = _subjects_params(tmp_path, "auto", ["wrist"], {"source": "patient", "patient": "wrist"})
    with pytest.raises(ConfigError, match="wrist has no references and none of train.fallback_subjects"):
        training_subjects(training_params(params))
    params = _subjects_params(tmp_path, "auto", ["nobody"], {"source": "patient", "patient": "nobody"})
    with pytest.raises(DataError, match="nobody.parquet: reference file not found"):
        training_subjects(training_params(params))


@pytest.mark.parametrize("subjects", ["virtual_01", 3, [1, 2]])
def test_subjects_are_a_list_of_names_or_auto(subjects):
    params = compose()
    params["train"]["subjects"] = subjects
    with pytest.raises(ConfigError, match="train.subjects must be a list of subject names or 'auto'"):
        train_config(params)


def test_the_presets_resolve_their_references():
    assert compose(["experiment=patient"])["train"]["subjects"] == compose(["experiment=wrist_patient"])["train"]["subjects"] == "auto"


def test_a_teacher_with_a_residual_policy_is_refused():
    params = compose(["sim.env.residual=baseline"])
    assert params["train"]["teacher"] != "none"
    with pytest.raises(ConfigError, match="x.yaml: train.teacher 'oracle' cannot label a residual"):
        training_params(params, "x.yaml")
    params["train"]["teacher"] = "none"
    assert training_params(params, "x.yaml").sim.env.residual == "baseline"
