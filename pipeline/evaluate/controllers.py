"""Controllers under evaluation: a trained ``controller.pt`` wrapped as a Controller, and the baselines.

A Controller (``pipeline.sim.baselines``) has ``reset(num_envs, seed)`` and
``act(obs, env) -> actions [N, 7] in [-1, 1]``. The trained controller outputs forces in N; the
wrapper maps them back to the environment's action space, a = 2·F/F_max − 1.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pipeline.errors import PipelineError

CONTROLLER_FILE = "controller.pt"


class ModelError(PipelineError):
    """A trained model that is missing, unreadable or does not fit the environment."""


def model_path(models_dir: str | Path, case: str, seed: int, variant: str = "") -> Path:
    """``models/<case>/[<variant>/]seed_<seed>/controller.pt``; ModelError naming it if that seed was
    not trained. ``variant``: ``generic`` for the controller trained on the generic tremor ranges
    beside a patient-trained one (``train.generic_baseline``)."""
    path = Path(models_dir) / case / variant / f"seed_{seed}" / CONTROLLER_FILE
    if not path.exists():
        what = "" if not variant else f" (the {variant}-trained controller: train.generic_baseline)"
        raise ModelError(path, f"no trained controller for case {case!r}, training seed {seed}{what} (was train@{case} "
                               f"run with this seed in train.seeds?)")
    return path


class TorchScriptController:
    """A ``controller.pt`` (observation [N, obs_dim] → forces [N, n] in N) as a Controller.

    ``obs_dim``, ``f_max`` (N per actuator) and ``action`` (``sim.env.action``) are the
    environment's; a model that expects another observation size, drives another number of
    actuators or another kind of action raises ModelError naming the file. A joint-torque model
    (meta ``action: torque``) outputs N·m per joint, handed to the environment as torque actions.
    A residual model (meta ``residual``, ``sim.env.residual``) needs an environment with the same
    residual base, which adds ρ·a to the base's action.
    """

    def __init__(self, path: str | Path, obs_dim: int, f_max: np.ndarray, action: str = "force", residual: str = "none"):
        self.path = Path(path)
        self.f_max = np.asarray(f_max, dtype=np.float64)
        extra = {"meta.json": ""}
        try:
            with warnings.catch_warnings():  # torch 2.13 deprecates TorchScript loading; the format is the contract
                warnings.simplefilter("ignore", DeprecationWarning)
                self.module = torch.jit.load(str(self.path), map_location="cpu", _extra_files=extra)
        except Exception as exc:  # torch raises RuntimeError/ValueError for a corrupt archive
            raise ModelError(self.path, f"cannot load TorchScript controller: {str(exc).splitlines()[0]}") from None
        self.meta: dict[str, Any] = json.loads(extra["meta.json"]) if extra["meta.json"] else {}
        model_obs = self.meta.get("obs_dim")
        if model_obs is not None and int(model_obs) != int(obs_dim):
            raise ModelError(self.path, f"model expects observations of size {model_obs}, the environment gives {obs_dim} "
                                        f"(observation mode {self.meta.get('obs_mode', '?')!r}; retrain or change sim config)")
        model_action = self.meta.get("action", "force")
        if model_action != action:
            raise ModelError(self.path, f"model outputs {model_action} actions, the environment takes {action} actions "
                                        f"(sim.env.action; retrain or change sim config)")
        model_residual = self.meta.get("residual", "none")
        if model_residual != residual:
            raise ModelError(self.path, f"model is a residual on the {model_residual!r} baseline, the environment's is "
                                        f"{residual!r} (sim.env.residual; retrain or change sim config)")
        self.torque_scale = np.asarray(self.meta.get("torque_scale_Nm", []), dtype=np.float64)
        self._torque_divisor = np.where(self.torque_scale > 0, self.torque_scale, 1.0)  # 0 off the tremor axes
        try:
            with torch.no_grad():
                out = self.module(torch.zeros(1, int(obs_dim)))
        except Exception as exc:
            raise ModelError(self.path, f"model does not accept observations of size {obs_dim}: "
                                        f"{str(exc).splitlines()[0]}") from None
        width, what = (self.torque_scale.size, "joint torques") if action == "torque" else (self.f_max.size, "forces")
        if tuple(out.shape) != (1, width):
            raise ModelError(self.path, f"model outputs shape {tuple(out.shape)[1:]}, expected ({width},) {what}")
        model_fmax = self.meta.get("f_max_N")
        if model_fmax is not None and not np.allclose(model_fmax, self.f_max):
            raise ModelError(self.path, f"model's actuator limits {model_fmax} N differ from the environment's {self.f_max.tolist()} N")
        self._torch = torch

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        """Stateless policy: nothing to reset."""

    def act(self, obs: np.ndarray, env: Any = None) -> np.ndarray:
        with self._torch.no_grad():
            out = self.module(self._torch.as_tensor(np.asarray(obs, dtype=np.float32))).numpy()
        if self.torque_scale.size:  # N·m → torque actions (0 off the tremor axes, where the scale is 0)
            return np.clip(out / self._torque_divisor, -1.0, 1.0)
        return np.clip(2.0 * out / self.f_max - 1.0, -1.0, 1.0)
