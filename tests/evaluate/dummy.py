"""An untrained stand-in for ``models/<case>/seed_<s>/``: random TorchScript controllers in the
trained controller's format (``pipeline.train.export``), for the tests of the evaluation."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import torch
import yaml
from torch import nn

from pipeline.io import atomic_dir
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
                      obs_mode: str = "paper", zs_dim: int = 8, variant: str = "") -> Path:
    """``models_dir/case/[variant/]seed_<seed>/controller.pt`` (+ config.yaml), random weights drawn
    from ``seed`` and ``variant`` (``generic``: the generic-trained baseline's directory); returns
    that directory."""
    generator = torch.Generator().manual_seed(seed + zlib.crc32(variant.encode()))
    f_max = np.asarray(f_max, dtype=np.float64)
    controller = Controller(_Encoder(obs_dim, zs_dim), _Actor(obs_dim, zs_dim, f_max.size), f_max)
    with torch.no_grad():
        for p in controller.parameters():
            p.copy_(torch.empty_like(p).uniform_(-0.5, 0.5, generator=generator))
    out = Path(models_dir) / case / variant / f"seed_{seed}"
    with atomic_dir(out) as tmp:
        save(controller, obs_dim, tmp / CONTROLLER_FILE, {"case": case, "obs_mode": obs_mode, "dummy": True,
                                                          "seed": seed})
        (tmp / CONFIG_FILE).write_text(yaml.safe_dump({"case": case, "obs_dim": obs_dim, "seed": seed, "dummy": True}))
    return out


def write_dummy_models(models_dir: str | Path, case: str, obs_dim: int, f_max: np.ndarray,
                       seeds: list[int] | tuple[int, ...] = (0, 1, 2), **kwargs) -> Path:
    """``write_dummy_model`` for every seed of ``seeds``; returns ``models_dir/case``."""
    for seed in seeds:
        write_dummy_model(models_dir, case, obs_dim, f_max, seed=seed, **kwargs)
    return Path(models_dir) / case
