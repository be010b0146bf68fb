"""The device's estimate of the tremor torque from its own sensors (disturbance observer, high-passed)."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.sim.vector_env import make_vector_env


@pytest.fixture(scope="module")
def refs(tmp_path_factory):
    path = make_reference_parquet(tmp_path_factory.mktemp("ref"), movements=["elbow_flexion", "shoulder_flexion"],
                                  takes=1, n_steps=(240,))
    return load_references([path])


@pytest.mark.parametrize("case, axis", [("EFE", 3), ("SFE", 0)])
def test_the_sensor_observation_estimates_the_past_tremor_torque_from_angles_rates_and_forces(refs, case, axis):
    sim = {"env": {"observation": {"mode": "sensor", "tremor_estimate": True}}}
    env = make_vector_env(refs, sim, 2, ranges="test", case=case, assignment="fixed")
    names = env.observation_layout()
    assert [n for n in names if n.startswith("tremor_estimate[t-1]")] == [
        f"tremor_estimate[t-1].{j}" for j in ("SFE", "SAA", "SEIR", "EFE", "FPS")]
    obs, _ = env.reset(seed=1)
    assert np.all(env.obs_buffer.view(obs, "tremor_estimate") == 0.0)  # nothing has acted yet
    rng = np.random.default_rng(0)
    estimate, truth = [], []
    for t in range(230):
        obs, _, _, _, info = env.step(rng.uniform(-1.0, -0.4, (2, 7)).astype(np.float32))  # some force, varying
        estimate.append(env.obs_buffer.view(obs, "tremor_estimate")[:, 0, axis] * env.max_tremor_torque[axis])
        truth.append(info["tremor_torque"][:, axis])
    estimate, truth = np.array(estimate)[20:], np.array(truth)[20:]  # past the high-pass's start
    assert np.corrcoef(estimate.ravel(), truth.ravel())[0, 1] > 0.85
    assert 0.7 < estimate.std() / truth.std() < 1.4
    off = {"env": {"observation": {"mode": "sensor", "tremor_estimate": False}}}
    assert "tremor_estimate" not in make_vector_env(refs, off, 1).obs_buffer.blocks
