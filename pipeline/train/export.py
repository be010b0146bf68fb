"""The deployable controller: one TorchScript file, observation in, actuator forces in newtons out.

``controller.pt`` wraps the trained SALE state encoder and the actor with the observation
normalisation and the action mapping of the environment::

    x  = (obs - obs_offset) / obs_scale          # the agent's input, as during training
    zs = encoder(x)                               # SALE state embedding
    a  = actor(x, zs)                             # in [-1, 1] per actuator
    F  = clamp((a + 1) / 2 * f_max, 0, f_max)     # N, per actuator

A policy trained with joint-torque actions (``sim.env.action: torque``) outputs instead the joint
torques it wants, τ = clamp(a, −1, 1) · torque_scale (N·m per joint, [SFE … WRUD], 0 off the tremor
axes), which the device allocates to its cables (``pipeline.sim.allocation``, as the environment's
``force_actions`` does); ``meta.json``'s ``action`` says which.

It needs nothing but ``torch`` (``torch.jit.load(path)``), takes ``[obs_dim]`` or ``[batch, obs_dim]``
float32 and returns forces (or torques) of the same leading shape. ``extra_files['meta.json']``
describes it (observation size and mode, actuator limits, action, case).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from torch import nn

from pipeline.io import atomic_dir, atomic_path

META_FILE = "meta.json"


class Controller(nn.Module):
    """Encoder + actor + observation normalisation + action-to-force mapping (see module doc)."""

    def __init__(self, encoder: nn.Module, actor: nn.Module, f_max: np.ndarray,
                 obs_offset: np.ndarray | None = None, obs_scale: np.ndarray | None = None,
                 torque_scale: np.ndarray | None = None):
        super().__init__()
        self.encoder = encoder
        self.actor = actor
        self.torque_output = torque_scale is not None  # joint-torque actions: outputs N·m, not N
        self.register_buffer("torque_scale", torch.zeros(1) if torque_scale is None
                             else torch.as_tensor(np.asarray(torque_scale, dtype=np.float32)))
        f_max_t = torch.as_tensor(np.asarray(f_max, dtype=np.float32))
        n_obs = None if obs_offset is None else len(obs_offset)
        self.register_buffer("f_max", f_max_t)
        self.register_buffer("obs_offset", torch.zeros(n_obs or 1) if obs_offset is None
                             else torch.as_tensor(np.asarray(obs_offset, dtype=np.float32)))
        self.register_buffer("obs_inv_scale", torch.ones(n_obs or 1) if obs_scale is None
                             else 1.0 / torch.as_tensor(np.asarray(obs_scale, dtype=np.float32)))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs - self.obs_offset) * self.obs_inv_scale
        single = x.dim() == 1
        if single:
            x = x.unsqueeze(0)
        zs = self.encoder(x)
        action = self.actor(x, zs)
        if self.torque_output:
            torques = torch.clamp(action, -1.0, 1.0) * self.torque_scale
            return torques.squeeze(0) if single else torques
        forces = torch.clamp((action + 1.0) * 0.5 * self.f_max, min=torch.zeros_like(self.f_max), max=self.f_max)
        return forces.squeeze(0) if single else forces


def script(controller: Controller, obs_dim: int) -> torch.jit.ScriptModule:
    """TorchScript of ``controller`` (CPU, float32, eval mode, frozen)."""
    controller = controller.to("cpu").float().eval()
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # TorchScript is what the device loads
        try:
            scripted = torch.jit.script(controller)
        except Exception:  # modules with Python-only constructs: trace both input ranks instead
            scripted = torch.jit.trace_module(controller, {"forward": (torch.zeros(2, obs_dim),)})
        return torch.jit.freeze(scripted.eval())


def save(controller: Controller, obs_dim: int, path: str | Path, meta: dict[str, Any]) -> torch.jit.ScriptModule:
    """Script ``controller`` and write it atomically to ``path`` with ``meta`` as ``meta.json``."""
    scripted = script(controller, obs_dim)
    meta = {"obs_dim": obs_dim, "f_max_N": controller.f_max.tolist(), **meta}
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.save(scripted, str(tmp), _extra_files={META_FILE: json.dumps(meta)})
    return scripted


def load_meta(path: str | Path) -> dict[str, Any]:
    """The ``meta.json`` stored in a controller file."""
    extra = {META_FILE: ""}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
    return json.loads(extra[META_FILE])


# ----------------------------------------------------------------------------------- model dir
ACTOR_FILE = "actor.pt"
ENCODER_FILE = "encoder.pt"
CONTROLLER_FILE = "controller.pt"
CONFIG_FILE = "config.yaml"


def write_model_dir(path: str | Path, modules: dict[str, nn.Module], env: Any, resolved: dict[str, Any]) -> Path:
    """``path/`` with actor.pt and encoder.pt (state dicts), controller.pt and config.yaml, atomically.

    ``modules`` are one agent's ``{"encoder", "actor"}`` (``TD7.export_modules(k)``, the TD7
    checkpoint policy); ``env`` its training environment: actuator limits, observation size and
    layout; ``resolved`` the configuration the run used (written as config.yaml).
    """
    base = env.unwrapped if hasattr(env, "unwrapped") else env
    f_max = np.asarray(base.f_max, dtype=np.float64)
    obs_dim = int(base.single_observation_space.shape[0])
    torque = bool(getattr(base, "torque_actions", False))
    torque_scale = np.asarray(base.max_tremor_torque) * base.tremor_mask if torque else None
    controller = Controller(modules["encoder"], modules["actor"], f_max, torque_scale=torque_scale)
    obs_cfg = getattr(getattr(base, "config", None), "observation", None)
    meta = {
        "case": resolved.get("case"),
        "axes": resolved.get("axes"),  # the tremor axes trained on (case auto: the patient's)
        "tremor_source": resolved.get("tremor_source"),  # generic or patient: the training episodes' tremor
        "obs_mode": getattr(obs_cfg, "mode", None),
        "observation_layout": list(base.observation_layout()) if hasattr(base, "observation_layout") else None,
        "actuators": list(getattr(base.exo, "names", [])) if hasattr(base, "exo") else None,
        "rate_hz": 1.0 / float(base.dt) if hasattr(base, "dt") else None,
        "input": "observation as the environment returns it (normalised), [obs_dim] or [batch, obs_dim] float32",
        "action": "torque" if torque else "force",
        "output": ("joint torques wanted on the tremor axes, N·m, [SFE, SAA, SEIR, EFE, FPS, WFE, WRUD], to be "
                   "allocated to the cables" if torque else "cable forces, N, clamped to [0, f_max_N]"),
    }
    if torque:
        meta["torque_scale_Nm"] = torque_scale.tolist()
    residual = getattr(getattr(base, "config", None), "residual_base", "none")
    if residual != "none":
        meta["residual"] = residual
        meta["residual_scale"] = float(base.residual_authority)  # this case's ρ (sim.env.residual_tremor_ref)
        if base.config.residual_tremor_ref > 0:
            meta["residual_tremor_ref_Nm"] = float(base.config.residual_tremor_ref)
        meta["output"] = (f"a residual a = 2·out/f_max_N − 1 on the {residual} baseline's cable-force action a_base: "
                          f"the command is clip(a_base + residual_scale·a, −1, 1)")
    if torque or residual != "none":  # the device's allocation shapes what the policy's output does
        meta["axis_balance"] = float(base.config.axis_balance)
    path = Path(path)
    with atomic_dir(path) as tmp:
        torch.save(modules["actor"].state_dict(), tmp / ACTOR_FILE)
        torch.save(modules["encoder"].state_dict(), tmp / ENCODER_FILE)
        save(controller, obs_dim, tmp / CONTROLLER_FILE, meta)
        (tmp / CONFIG_FILE).write_text(yaml.safe_dump(resolved, sort_keys=False, default_flow_style=None, width=100))
    return path
