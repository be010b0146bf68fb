"""An untrained stand-in for ``models/<case>/``: a random TorchScript controller in the trained
controller's format (``pipeline.train.export``), for tests and smoke runs of the evaluation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from pipeline.train.export import CONFIG_FILE, CONTROLLER_FILE, Controller, save


class _Encoder(nn.Module):
    def __init__(self, obs_dim: int, zs_dim: int):
        super().__init__()
        self.layer = nn.Linear(obs_dim, zs_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.layer(x))


class _Actor(nn.Module):
    def __init__(self, obs_dim: int, zs_dim: int, action_dim: int):
        super().__init__()
        self.layer = nn.Linear(obs_dim + zs_dim, action_dim)

    def forward(self, x: torch.Tensor, zs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.layer(torch.cat([x, zs], dim=-1)))


def write_dummy_model(models_dir: str | Path, case: str, obs_dim: int, f_max: np.ndarray, seed: int = 0,
                      obs_mode: str = "paper", zs_dim: int = 8) -> Path:
    """``models_dir/case/controller.pt`` (+ config.yaml) with random weights; returns the directory."""
    import yaml

    from pipeline.io import atomic_dir

    torch.manual_seed(seed)
    f_max = np.asarray(f_max, dtype=np.float64)
    controller = Controller(_Encoder(obs_dim, zs_dim), _Actor(obs_dim, zs_dim, f_max.size), f_max)
    with atomic_dir(Path(models_dir) / case) as tmp:
        save(controller, obs_dim, tmp / CONTROLLER_FILE, {"case": case, "obs_mode": obs_mode, "dummy": True})
        (tmp / CONFIG_FILE).write_text(yaml.safe_dump({"case": case, "obs_dim": obs_dim, "dummy": True}))
    return Path(models_dir) / case
