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
