"""Domain randomisation: the ranges of docs/model.md §4 in config, draws inside them, reproducible."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.config import compose
from pipeline.errors import ConfigError
from tests.shipped import D_NOMINAL, I_NOMINAL, K_NOMINAL, NOMINAL, shipped_config, sim_changed
from pipeline.sim.exo import ExoLayoutConfig
from pipeline.sim.physics import PhysicsConfig, load_physics, physics_config
from pipeline.sim.randomisation import RandomisationConfig, RandomisationRanges, sample_episode_params

TABLE = {  # docs/model.md §4: training, testing
    "anatomy_scale": ([0.9, 1.1], [0.875, 1.125]),
    "precision": ([0.97, 1.03], [0.96, 1.04]),
    "shift": ([0.0, 0.02], [0.0, 0.025]),
    "f1": ([4.0, 6.0], [3.75, 6.25]),
    "f2": ([8.0, 12.0], [7.5, 12.5]),
    "amplitude": ([0.1, 1.0], [0.05, 1.05]),
    "a1_db": ([-5.0, 0.0], [-5.0, 0.0]),
    "a2_db": ([-20.0, -10.0], [-20.0, -10.0]),
}


def test_config_ranges_are_the_paper_table():
    cfg = physics_config(compose()["sim"])
    # the default layout is ours (conf/sim/default.yaml), the paper's is sim/exo=paper
    assert cfg.exo.name == "cuff" and physics_config(compose(["sim/exo=paper"])["sim"]).exo.name == "paper"
    for name, (train, test) in TABLE.items():
        assert getattr(cfg.randomisation.train, name) == train
        assert getattr(cfg.randomisation.test, name) == test
    assert load_physics() == cfg  # params.yaml is current


def test_beyond_ranges_contain_the_test_ranges_on_every_physical_and_tremor_range():
    cfg = physics_config(compose()["sim"]).randomisation
    assert cfg.beyond == shipped_config(RandomisationConfig).beyond
    for name in ("anatomy_scale", "precision", "shift", "f1", "f2", "amplitude"):
        (lo, hi), (test_lo, test_hi) = getattr(cfg.beyond, name), getattr(cfg.test, name)
        assert lo <= test_lo and test_hi < hi, name


def test_every_drawn_anatomy_is_positive_definite_even_far_beyond_the_ranges():
    wide = dataclasses.replace(shipped_config(RandomisationRanges), anatomy_scale=[0.8, 1.2])  # ~11 % of plain draws indefinite
    rng = np.random.default_rng(0)
    for _ in range(400):
        d = sample_episode_params(rng, wide, 7, NOMINAL)
        assert all(np.linalg.eigvalsh(m).min() > 0 for m in (d.inertia, d.damping, d.stiffness))
    hopeless = dataclasses.replace(shipped_config(RandomisationRanges), anatomy_scale=[0.0, 0.0])  # no arm: an error, not a hang
    with pytest.raises(ValueError, match="anatomy_scale.*positive definite"):
        sample_episode_params(rng, hopeless, 7, NOMINAL)


@pytest.mark.parametrize("which", ["train", "test", "beyond"])
def test_draws_lie_inside_their_ranges(which):
    r: RandomisationRanges = getattr(shipped_config(RandomisationConfig), which)
    rng = np.random.default_rng(0)
    draws = [sample_episode_params(rng, r, 7, NOMINAL) for _ in range(300)]
    for name, nominal in (("inertia", I_NOMINAL), ("damping", D_NOMINAL), ("stiffness", K_NOMINAL)):
        mats = np.array([getattr(d, name) for d in draws])
        nz = nominal != 0
        ratio = mats[:, nz] / nominal[nz]
        assert r.anatomy_scale[0] <= ratio.min() and ratio.max() <= r.anatomy_scale[1]
        np.testing.assert_array_equal(mats, mats.transpose(0, 2, 1))
        assert np.all(mats[:, ~nz] == 0)
    prec = np.array([d.precision for d in draws])
    shift = np.abs(np.array([d.shifts for d in draws]))
    assert prec.shape == (300, 7) and r.precision[0] <= prec.min() and prec.max() <= r.precision[1]
    assert r.shift[0] <= shift.min() and shift.max() <= r.shift[1] and shift.max() > 0.9 * r.shift[1]
    assert np.mean(np.array([d.shifts for d in draws]) > 0) == pytest.approx(0.5, abs=0.05)  # both signs
    for name in ("f1", "f2", "amplitude"):
        v = np.array([getattr(d.tremor, name) for d in draws])
        lo, hi = getattr(r, name)
        assert lo <= v.min() and v.max() <= hi and v.max() - v.min() > 0.8 * (hi - lo)
    for name in ("a1_db", "a2_db"):
        v = np.array([getattr(d.tremor, name) for d in draws])
        assert v.shape == (300, 7) and getattr(r, name)[0] <= v.min() and v.max() <= getattr(r, name)[1]


def test_same_seed_same_episode_other_seed_other_episode():
    r = shipped_config(RandomisationRanges)
    a = sample_episode_params(np.random.default_rng(7), r, 7, NOMINAL)
    b = sample_episode_params(np.random.default_rng(7), r, 7, NOMINAL)
    c = sample_episode_params(np.random.default_rng(8), r, 7, NOMINAL)
    np.testing.assert_array_equal(a.stiffness, b.stiffness)
    np.testing.assert_array_equal(a.tremor.phase1, b.tremor.phase1)
    assert a.tremor.f1 == b.tremor.f1 != c.tremor.f1


def test_impossible_values_are_rejected_with_the_key_named():
    cable = {"name": "c", "anchor_body": "elbow", "anchor": [0, 0, 1], "attachment_body": "torso", "attachment": [0, 0, 0],
             "f_max": 1.0, "via": []}
    for changes, word in [({"randomisation": {"train": {"f1": [6.0, 4.0]}}}, "f1"),
                          ({"randomisation": {"train": {"f3": [4.0, 6.0]}}}, "f3"), ({"dt": 0.0}, "dt"),
                          ({"tremor": {"max_torque": [1.0, 2.0]}}, "max_torque"),
                          ({"exo": {"name": "x", "cables": [cable]}}, "elbow"),
                          ({"exo": {"name": "x", "cables": [{"name": "c"}]}}, "missing configuration key 'sim.exo.cables")]:
        with pytest.raises(ConfigError, match=word):
            physics_config(sim_changed(changes))
    physics_config(sim_changed({"env": {"anything": 1}}))  # the environment's own section is not ours to check
