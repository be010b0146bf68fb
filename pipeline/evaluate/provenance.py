"""What a report was produced with: the configuration in a few named settings, the git revision, and
every setting that differs from the paper's configuration (``experiment=paper_full``, the paper as written, composed from conf/).
"""

from __future__ import annotations

import dataclasses
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pipeline.config import CONF_DIR, compose

#: Settings that say nothing about what was computed (where outputs go, multirun bookkeeping).
IGNORED_PREFIXES = ("hydra.",)


@dataclasses.dataclass
class Provenance:
    layout: str  # sim.exo.name: the actuator layout
    observation: str  # sim.env.observation.mode, or the study's modes where only the study trains
    action: str  # sim.env.action (and the residual, where there is one)
    agent: str  # the conf/agent preset the agent settings equal, or the closest one and how many differ
    budget: str  # training steps per seed, environment copies, evaluation episodes
    reward: dict[str, Any]  # the weights of sim.env.reward's form, with the form
    seeds: list[int]  # train.seeds
    revision: str  # git revision of the code ("unknown" outside a git checkout)
    differences: list[tuple[str, Any, Any]]  # (dotted key, this run's value, experiment=paper_full's value)


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as ``{"a.b.c": value}``; lists are values."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def differences(params: Mapping[str, Any], reference: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """Every dotted key whose value differs between ``params`` and ``reference`` (missing = None)."""
    a, b = flatten(params), flatten(reference)
    keys = sorted(set(a) | set(b))
    return [(k, a.get(k), b.get(k)) for k in keys if a.get(k) != b.get(k) and not k.startswith(IGNORED_PREFIXES)]


def agent_preset(agent: Mapping[str, Any], conf_dir: Path = CONF_DIR) -> str:
    """The conf/agent preset whose composition equals ``agent``; else the closest and the count of
    settings that differ from it."""
    distances = {}
    for path in sorted((conf_dir / "agent").glob("*.yaml")):
        preset = compose([f"agent={path.stem}"], conf_dir)["agent"]
        distances[path.stem] = len(differences(agent, preset))
    if not distances:
        return "custom"
    best = min(distances, key=distances.get)
    return best if distances[best] == 0 else f"{best} with {distances[best]} setting(s) changed"


def git_revision(root: Path) -> str:
    """Short commit hash of ``root``'s checkout, marked when tracked files have uncommitted changes."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                             check=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--"], cwd=root, capture_output=True,
                               timeout=30).returncode != 0
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{rev} (with uncommitted changes)" if dirty else rev


_RESIDUAL = {"baseline": "each observation's baseline (classical, predictive)"}  # sim.env.residual


def describe(params: Mapping[str, Any], root: Path = Path("."), conf_dir: Path = CONF_DIR) -> Provenance:
    """The ``Provenance`` of a run with ``params`` (the whole params.yaml) in checkout ``root``."""
    sim, train, evaluate = params.get("sim", {}), params.get("train", {}), params.get("evaluate", {})
    env = sim.get("env", {})
    observation = str(env.get("observation", {}).get("mode", "?"))
    study_modes = list(params.get("study", {}).get("observations") or [])
    if study_modes:  # the study trains in each of its modes; the per-case stages (if any) in sim's
        observation = (f"{', '.join(study_modes)} (study)" if not params.get("cases")
                       else f"{observation} (per-case stages); {', '.join(study_modes)} (study)")
    budget = (f"{train.get('steps')} environment steps per seed over {train.get('num_envs')} environment copies; "
              f"evaluation {evaluate.get('episodes_per_recording')} episode(s) per reference recording")
    return Provenance(
        layout=str(sim.get("exo", {}).get("name", "?")),
        observation=observation,
        action=(f"{env.get('action', 'force')} actions"
                + ("" if env.get("residual", "none") == "none"
                   else f", a residual on {_RESIDUAL.get(env['residual'], env['residual'])} "
                        f"(scale {env.get('residual_scale')}"
                        + (f" per {env['residual_tremor_ref']:g} N·m of the case's peak tremor torque"
                           if env.get("residual_tremor_ref", 0) > 0 else "") + ")")),
        agent=agent_preset(params.get("agent", {}), conf_dir),
        budget=budget,
        reward=_reward_settings(env.get("reward", {})),
        seeds=list(train.get("seeds", [])),
        revision=git_revision(root),
        differences=differences(params, compose(["experiment=paper_full"], conf_dir)),
    )


def _reward_settings(reward: Mapping[str, Any]) -> dict[str, Any]:
    """The reward's form and that form's settings (the paper form's with its drift)."""
    form = reward.get("form", "relative")
    settings = dict(reward.get(form, {}))
    if form == "paper":
        settings["drift"] = reward.get("drift", "torque")
    return {"form": form, **settings}


def _value(v: Any, limit: int = 48) -> str:
    text = "–" if v is None else str(v)
    if len(text) > limit:
        return f"a list of {len(v)}" if isinstance(v, (list, tuple)) else text[: limit - 1] + "…"
    return text


def markdown_lines(p: Provenance) -> list[str]:
    """The report's configuration header."""
    reward = ", ".join(f"{k} {v}" for k, v in p.reward.items())
    lines = [
        "## Configuration", "",
        f"- actuator layout: **{p.layout}**; observation: **{p.observation}**; {p.action}; agent: **{p.agent}**",
        f"- budget: {p.budget}",
        f"- training seeds: {p.seeds}",
        f"- reward: {reward}",
        f"- code revision: `{p.revision}`",
        "",
        f"Settings that differ from `experiment=paper_full` ({len(p.differences)}):",
        "",
        "| setting | this run | experiment=paper_full |",
        "| --- | --- | --- |",
    ]
    lines += [f"| `{k}` | {_value(a)} | {_value(b)} |" for k, a, b in p.differences]
    return lines + [""]
