"""conf/train/default.yaml and TrainConfig agree; unknown keys are rejected."""

import dataclasses

import pytest
import yaml

from pipeline.config import CONF_DIR, compose, typed
from pipeline.errors import ConfigError
from pipeline.train.config import TrainConfig


def test_default_yaml_equals_dataclass_defaults():
    values = yaml.safe_load((CONF_DIR / "train" / "default.yaml").read_text())
    assert values == dataclasses.asdict(TrainConfig())


def test_unknown_train_key_is_rejected_with_its_name():
    with pytest.raises(ConfigError, match="stepz"):
        typed(TrainConfig, {"stepz": 10}, "params.yaml", "train")


def test_experiment_paper_is_the_papers_budget():
    params = compose(["experiment=paper"])
    cfg = typed(TrainConfig, params["train"])
    assert cfg.steps == 6_000_000 and cfg.num_envs == 8
