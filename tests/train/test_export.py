"""The exported controller: TorchScript, forces in N within [0, F_max], loadable without this package."""

import json
import subprocess
import sys

import numpy as np
import torch

from tests.shipped import td7_config
from pipeline.agent import TD7, TD7Config
from pipeline.train.export import Controller, load_meta, save

OBS, ACT = 12, 7
F_MAX = np.array([20.0, 20.0, 40.0, 40.0, 30.0, 30.0, 10.0])


def _controller(seed=0):
    agent = TD7(OBS, ACT, td7_config(zs_dim=8, encoder_hidden=8, critic_hidden=8, actor_hidden=8), seeds=[seed])
    m = agent.export_modules(0)
    return agent, Controller(m["encoder"], m["actor"], F_MAX)


def test_forces_are_the_policy_mapped_to_newtons_and_clamped(tmp_path):
    agent, ctrl = _controller()
    obs = np.random.default_rng(0).normal(size=(64, OBS)).astype(np.float32) * 5
    scripted = save(ctrl, OBS, tmp_path / "controller.pt", {"case": "EFE"})
    forces = scripted(torch.as_tensor(obs)).numpy()
    expected = (agent.act(obs[None], use_checkpoint=True)[0] + 1) / 2 * F_MAX
    np.testing.assert_allclose(forces, expected, rtol=1e-5, atol=1e-4)
    assert (forces >= 0).all() and (forces <= F_MAX + 1e-6).all()
    assert scripted(torch.as_tensor(obs[0])).shape == (ACT,)
    assert load_meta(tmp_path / "controller.pt")["f_max_N"] == F_MAX.tolist()


def test_loads_and_runs_in_isolated_python_without_pipeline(tmp_path):
    _, ctrl = _controller()
    path = tmp_path / "controller.pt"
    save(ctrl, OBS, path, {"case": "EFE"})
    code = (
        "import sys; sys.modules['pipeline'] = None\n"  # any import of this package now fails
        "import json, torch\n"
        f"extra = {{'meta.json': ''}}; m = torch.jit.load({str(path)!r}, _extra_files=extra)\n"
        f"f = m(torch.zeros(3, {OBS}))\n"
        "print(json.dumps({'shape': list(f.shape), 'min': float(f.min()), 'max': float(f.max()), "
        "'meta': json.loads(extra['meta.json'])['case']}))\n"
    )
    out = subprocess.run([sys.executable, "-I", "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["shape"] == [3, ACT] and result["meta"] == "EFE"
    assert 0 <= result["min"] and result["max"] <= F_MAX.max()
