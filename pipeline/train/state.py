"""Full training-state checkpoints: written atomically, resumed from, refused when they do not fit.

One file per training batch, e.g. ``checkpoints/<case>/state.pt`` for the seeds of a case (the
latest only: the replay buffers make it large). It holds what the batch trainer returns from
``state_dict()`` (every member's networks, optimisers and replay buffers, noise, step counters, the
pickled environments, RNG states), torch's global RNG states, each member's metric history logged
so far, and a fingerprint of everything that decides what is computed (configuration, observation
and action sizes, the reference recordings). The spec names the members (``cases`` and ``seeds``,
one entry per member): a checkpoint of other members, or whose fingerprint differs from the run's,
is a ConfigError; one that cannot be read is a DataError.
"""

from __future__ import annotations

import hashlib
import json
import logging
import pickle
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from pipeline.errors import ConfigError, DataError
from pipeline.io import atomic_path

log = logging.getLogger(__name__)

FORMAT_VERSION = 2  # 2: batched members, history per member
STATE_FILE = "state.pt"


def fingerprint(spec: dict[str, Any]) -> str:
    """A stable hash of a JSON-able description of the run."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def differences(saved: dict[str, Any], current: dict[str, Any], limit: int = 5) -> list[str]:
    """Human-readable 'key: saved -> current' for the keys that differ."""
    a, b = _flatten(saved), _flatten(current)
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k, "<absent>") != b.get(k, "<absent>"))
    lines = [f"{k}: {a.get(k, '<absent>')!r} -> {b.get(k, '<absent>')!r}" for k in keys[:limit]]
    if len(keys) > limit:
        lines.append(f"... and {len(keys) - limit} more")
    return lines


@dataclass
class TrainingState:
    """What a checkpoint holds, as loaded."""

    spec: dict[str, Any]
    trainer: dict[str, Any]  # pipeline.agent.Trainer.state_dict(): agents, loop, noise, RNG and pickled environments
    env_steps: int  # per member
    history: dict[str, list[dict[str, float]]] = field(default_factory=dict)  # member name -> logged rows
    torch_rng: dict[str, Any] = field(default_factory=dict)


def capture_torch_rng() -> dict[str, Any]:
    state: dict[str, Any] = {"cpu": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_torch_rng(state: dict[str, Any]) -> None:
    if "cpu" in state:
        torch.set_rng_state(state["cpu"])
    if "cuda" in state and torch.cuda.is_available() and len(state["cuda"]) == torch.cuda.device_count():
        torch.cuda.set_rng_state_all(state["cuda"])


def _members(spec: dict[str, Any]) -> str:
    cases, seeds = list(spec.get("cases", [])), list(spec.get("seeds", []))
    if len(set(cases)) == 1:
        return f"seeds {seeds} of case {cases[0]}"
    return "members [" + ", ".join(f"{c}/seed_{s}" for c, s in zip(cases, seeds)) + "]"


def save(directory: str | Path, state: TrainingState) -> Path:
    """Write ``directory/state.pt`` atomically (a kill mid-write leaves the previous one intact)."""
    path = Path(directory) / STATE_FILE
    payload = {
        "format_version": FORMAT_VERSION,
        "fingerprint": fingerprint(state.spec),
        "spec": state.spec,
        "env_steps": int(state.env_steps),
        "trainer": state.trainer,
        "history": state.history,
        "torch_rng": state.torch_rng,
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    log.info("checkpoint at %d environment steps -> %s", state.env_steps, path)
    return path


def load(directory: str | Path, spec: dict[str, Any], map_location: str | torch.device = "cpu") -> TrainingState | None:
    """The checkpoint in ``directory``, or None where there is none.

    Raises DataError for a file that cannot be read as a checkpoint, ConfigError for one written by
    a run with another configuration, observation size or reference set (``spec``).
    """
    path = Path(directory) / STATE_FILE
    if not path.exists():
        return None
    try:
        # Our own file (full training state with numpy buffers and RNG states), hence not weights_only.
        payload = torch.load(path, map_location=map_location, weights_only=False)
    except (pickle.UnpicklingError, EOFError, RuntimeError, zipfile.BadZipFile, ValueError, OSError,
            AttributeError, ImportError, KeyError, TypeError) as exc:
        raise DataError(path, f"corrupt or truncated training checkpoint ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'}); delete it to train afresh") from None
    required = {"format_version", "fingerprint", "spec", "env_steps", "trainer"}
    if not isinstance(payload, dict) or not required <= payload.keys():
        raise DataError(path, "not a training checkpoint of this pipeline (keys missing); delete it to train afresh")
    if payload["format_version"] != FORMAT_VERSION:
        raise DataError(path, f"checkpoint format {payload['format_version']} is not the supported "
                              f"{FORMAT_VERSION}; delete it to train afresh")
    saved_members = (payload["spec"].get("cases"), payload["spec"].get("seeds"))
    if saved_members != (spec.get("cases"), spec.get("seeds")):
        raise ConfigError(path, f"checkpoint trains {_members(payload['spec'])}, this run {_members(spec)}; "
                                f"delete {path.parent} to train afresh")
    if payload["fingerprint"] != fingerprint(spec):
        diff = "; ".join(differences(payload["spec"], spec)) or "fingerprint differs"
        raise ConfigError(path, f"checkpoint was written by a different run ({diff}); "
                                f"delete {path.parent} to train afresh with the new settings")
    return TrainingState(
        spec=payload["spec"],
        trainer=payload["trainer"],
        env_steps=int(payload["env_steps"]),
        history=dict(payload.get("history", {})),
        torch_rng=payload.get("torch_rng", {}),
    )
