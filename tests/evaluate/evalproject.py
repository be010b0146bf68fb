"""Helpers for the evaluation tests: small params for a tiny fixture project."""

from __future__ import annotations

from pathlib import Path

import yaml

from pipeline.config import compose

SUBJECT = "virtual_01"
MOVEMENTS = ("shoulder_flexion", "elbow_flexion")
N_STEPS = 96  # 2.4 s per recording: short enough to be fast


def small_params(**evaluate) -> dict:
    """params.yaml as composed from conf/, on the fixture subject, 1 episode, no animation."""
    params = compose()
    params["data"]["subjects"] = [SUBJECT]
    params["evaluate"].update({"episodes_per_recording": 1, "gif_frames": 0, **evaluate})
    return params


def write_params(root: Path, params: dict) -> Path:
    path = root / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path
