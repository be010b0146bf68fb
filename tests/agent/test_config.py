"""conf/agent/td7.yaml is the original TD7; the paper variant sets the paper's values; bad keys fail."""

from __future__ import annotations

import pytest

from pipeline.agent import TD7Config
from pipeline.config import compose, shipped
from pipeline.errors import ConfigError
from tests.shipped import td7_config


def test_td7_yaml_is_the_original_td7():
    c = td7_config()
    assert (c.batch_size, c.zs_dim, c.critic_hidden, c.lr, c.discount) == (256, 256, 256, 3e-4, 0.99)
    assert (c.target_update_interval, c.policy_update_interval, c.lap_alpha, c.lap_min_priority) == (250, 2, 0.4, 1.0)
    assert (c.exploration_noise, c.target_policy_noise, c.target_noise_clip, c.start_steps) == (0.1, 0.2, 0.5, 25_000)
    assert (c.checkpoint_reset_weight, c.steps_before_checkpointing, c.max_eps_early, c.max_eps_late) == (0.9, 750_000, 1, 20)
    assert not (c.per_group_replay or c.noise_decay) and c.noise_type == "gaussian"


def test_paper_variant_composes_the_papers_changes():
    c = TD7Config.from_dict(compose(["agent=td7_paper"])["agent"])
    assert (c.zs_dim, c.encoder_hidden, c.critic_hidden, c.actor_hidden, c.weight_decay) == (300, 300, 320, 300, 1e-7)
    assert c.per_group_replay and (c.group_capacity, c.batch_per_group) == (250_000, 128)
    assert c.noise_decay and c.noise_type == "pink" and c.pink_beta == 1.0


@pytest.mark.parametrize("values, match", [({"zs_dimm": 3}, "zs_dimm"), ({"noise_type": "brown"}, "noise_type"),
                                           ({"batch_size": 0}, "batch_size"), ({"lr": "fast"}, "lr")])
def test_unknown_keys_and_bad_values_are_rejected(values, match):
    with pytest.raises(ConfigError, match=match):
        TD7Config.from_dict({**shipped("agent"), **values})


def test_a_missing_key_is_named():
    values = shipped("agent")
    del values["discount"]
    with pytest.raises(ConfigError, match="missing configuration key 'agent.discount'"):
        TD7Config.from_dict(values)
