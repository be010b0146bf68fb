"""A batch of seeds killed with SIGKILL resumes from its last checkpoint and ends bit-for-bit where
an uninterrupted run ends, for every seed (CPU)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from tests.train.conftest import tiny_params, write_params

ROOT = Path(__file__).resolve().parents[2]


def _stage(params_path: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "pipeline.stages.train", "EFE", "--params", str(params_path), "--no-progress",
            "--models", str(out / "models"), "--checkpoints", str(out / "checkpoints"), "--live", str(out / "live")]


def _env():
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


SEEDS = (0, 1, 2)


def _weights(out: Path) -> dict[str, torch.Tensor]:
    weights = {}
    for seed in SEEDS:
        model = out / "models" / "EFE" / f"seed_{seed}"
        weights.update({f"{seed}.actor.{k}": v for k, v in torch.load(model / "actor.pt").items()})
        weights.update({f"{seed}.encoder.{k}": v for k, v in torch.load(model / "encoder.pt").items()})
    return weights


@pytest.mark.slow
@pytest.mark.training
def test_sigkill_then_resume_equals_uninterrupted_run(tmp_path):
    # enough updates after the first checkpoint that the kill lands well before the end
    params = tiny_params(tmp_path, seeds=list(SEEDS), steps=960, checkpoint_every=80, log_every=80)
    params["agent"]["updates_per_transition"] = 0.5
    params_path = write_params(tmp_path, params)

    whole, killed = tmp_path / "whole", tmp_path / "killed"
    subprocess.run(_stage(params_path, whole), cwd=ROOT, env=_env(), check=True, capture_output=True, timeout=300)

    proc = subprocess.Popen(_stage(params_path, killed), cwd=ROOT, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    state_file = killed / "checkpoints" / "EFE" / "state.pt"
    deadline = time.monotonic() + 240
    while not state_file.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the run finished before it could be killed: enlarge the budget"
    assert state_file.exists() and not (killed / "models" / "EFE").exists()

    resumed = subprocess.run(_stage(params_path, killed), cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert "resumed from" in resumed.stderr

    a, b = _weights(whole), _weights(killed)
    assert a.keys() == b.keys() and len(a) > 3 * 4
    for k in a:
        assert torch.equal(a[k], b[k]), k
    for seed in SEEDS:  # each seed's curve covers the whole budget (history replayed from the checkpoint)
        curve = (killed / "live" / "EFE" / f"seed_{seed}" / "plots" / "metrics" / "train" / "updates.tsv")
        lines = curve.read_text().splitlines()[1:]
        assert [int(line.split("\t")[0]) for line in lines] == list(range(80, 961, 80)), seed
        whole_curve = whole / "live" / "EFE" / f"seed_{seed}" / "plots" / "metrics" / "train" / "updates.tsv"
        assert [ln.split("\t")[1] for ln in lines] == [ln.split("\t")[1] for ln in whole_curve.read_text().splitlines()[1:]]
