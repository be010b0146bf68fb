"""params.yaml is the composition of conf/; typed sections reject missing and unknown keys; from_conf gives the shipped values."""

from __future__ import annotations

import dataclasses

import pytest
from hydra.errors import ConfigCompositionException

from pipeline.config import PARAMS_FILE, compose, from_conf, load_params, shipped, typed
from pipeline.errors import ConfigError


def test_params_yaml_equals_composition_of_conf():
    assert load_params(PARAMS_FILE) == compose(), "params.yaml is stale: run `make params`"


def test_override_with_typo_is_rejected_by_hydra():
    with pytest.raises(ConfigCompositionException, match="seeed"):
        compose(["seeed=3"])


def test_experiment_paper_composes_all_fifteen_cases():
    cases = compose(["experiment=paper_full"])["cases"]
    assert len(cases) == 15 and len(set(cases)) == 15


@dataclasses.dataclass
class _Inner:
    rate_hz: float


@dataclasses.dataclass
class _Outer:
    name: str
    inner: _Inner


def test_typed_rejects_unknown_key_and_names_it():
    with pytest.raises(ConfigError, match="rate_hzz"):
        typed(_Outer, {"inner": {"rate_hzz": 1.0}}, "params.yaml", "demo")


def test_typed_rejects_wrong_type():
    with pytest.raises(ConfigError, match="rate_hz"):
        typed(_Outer, {"inner": {"rate_hz": "fast"}}, "params.yaml", "demo")


def test_typed_builds_nested_values():
    cfg = typed(_Outer, {"name": "x", "inner": {"rate_hz": 100}})
    assert cfg == _Outer(name="x", inner=_Inner(rate_hz=100.0))


@pytest.mark.parametrize("values, missing", [({"name": "x", "inner": {}}, "demo.inner.rate_hz"),
                                             ({"inner": {"rate_hz": 1.0}}, "demo.name")])
def test_typed_names_a_missing_key(values, missing):
    with pytest.raises(ConfigError, match=f"missing configuration key '{missing}'"):
        typed(_Outer, values, "params.yaml", "demo")


def test_from_conf_is_the_shipped_section_with_overrides():
    assert shipped("agent") == compose()["agent"]
    assert shipped("agent", ["agent=td7_paper"])["noise_type"] == "pink"

    @dataclasses.dataclass
    class Fusion:
        use_magnetometer: bool
        correction_rate: float

    with pytest.raises(ConfigError, match="gyro_noise"):  # conf/ has keys the class lacks
        from_conf(Fusion, "fusion")
    a = shipped("agent")
    a["lr"] = -1.0
    assert shipped("agent")["lr"] > 0, "a caller's edit must not reach the next caller"


def test_dvc_hydra_composition_matches_params_yaml(tmp_path):
    """What `dvc exp run` would write (DVC's own composer) equals the committed params.yaml."""
    import yaml
    from dvc.utils.hydra import compose_and_dump

    from pipeline.config import CONF_DIR

    out = tmp_path / "params.yaml"
    compose_and_dump(out, str(CONF_DIR), None, "config", str(tmp_path), [])
    assert yaml.safe_load(out.read_text()) == load_params(PARAMS_FILE)


def _typed_sections(params: dict) -> dict[str, object]:
    """Every section of ``params`` as the stages type it."""
    from pipeline.imu.ekf import FusionConfig
    from pipeline.imu.ingest import IngestConfig
    from pipeline.imu.reference import ReferenceConfig
    from pipeline.study.config import study_params
    from pipeline.tremor.identify import TremorIdentificationConfig

    p = study_params(params)
    return {"ingest": typed(IngestConfig, params["ingest"]), "fusion": typed(FusionConfig, params["fusion"]),
            "reference": typed(ReferenceConfig, params["reference"]),
            "tremor": typed(TremorIdentificationConfig, params["tremor"]),
            "sim": p.sim, "agent": p.agent, "train": p.train, "evaluate": p.evaluate, "study": p.study}


def _dataclasses_in(obj: object) -> set[type]:
    if dataclasses.is_dataclass(obj):
        return {type(obj)} | {c for f in dataclasses.fields(obj) for c in _dataclasses_in(getattr(obj, f.name))}
    if isinstance(obj, (list, tuple)):
        return {c for x in obj for c in _dataclasses_in(x)}
    return set()


@pytest.mark.parametrize("overrides", [[], ["experiment=paper"], ["experiment=wrist_patient"]])
def test_the_values_live_in_conf_alone_and_the_types_cover_every_key(overrides):
    """No configuration dataclass holds a default, and every key of the composition is a typed field."""
    from pipeline.sim.env_config import sim_section

    params = compose(overrides)
    sections = _typed_sections(params)
    classes = {c for s in sections.values() for c in _dataclasses_in(s)}
    assert len(classes) > 25
    with_defaults = sorted(f"{c.__name__}.{f.name}" for c in classes for f in dataclasses.fields(c)
                           if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING)
    assert not with_defaults, f"defaults belong in conf/, not in the dataclasses: {with_defaults}"
    for name, typed_section in sections.items():
        as_dict = sim_section(typed_section) if name == "sim" else dataclasses.asdict(typed_section)
        assert as_dict == params[name], f"section {name}: conf/ and its types differ"
