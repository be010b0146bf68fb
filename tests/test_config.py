"""params.yaml is the composition of conf/; typed sections reject unknown keys."""

from __future__ import annotations

import dataclasses

import pytest
from hydra.errors import ConfigCompositionException

from pipeline.config import PARAMS_FILE, compose, load_params, typed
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
    rate_hz: float = 40.0


@dataclasses.dataclass
class _Outer:
    name: str = "x"
    inner: _Inner = dataclasses.field(default_factory=_Inner)


def test_typed_rejects_unknown_key_and_names_it():
    with pytest.raises(ConfigError, match="rate_hzz"):
        typed(_Outer, {"inner": {"rate_hzz": 1.0}}, "params.yaml", "demo")


def test_typed_rejects_wrong_type():
    with pytest.raises(ConfigError, match="rate_hz"):
        typed(_Outer, {"inner": {"rate_hz": "fast"}}, "params.yaml", "demo")


def test_typed_fills_defaults_and_nested_values():
    cfg = typed(_Outer, {"inner": {"rate_hz": 100}})
    assert cfg == _Outer(name="x", inner=_Inner(rate_hz=100.0))


def test_dvc_hydra_composition_matches_params_yaml(tmp_path):
    """What `dvc exp run` would write (DVC's own composer) equals the committed params.yaml."""
    import yaml
    from dvc.utils.hydra import compose_and_dump

    from pipeline.config import CONF_DIR

    out = tmp_path / "params.yaml"
    compose_and_dump(out, str(CONF_DIR), None, "config", str(tmp_path), [])
    assert yaml.safe_load(out.read_text()) == load_params(PARAMS_FILE)
