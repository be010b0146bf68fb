"""The subject's arm as the tremor torque τ = I·q̈ + D·q̇ + K·q sees it.

``body_matrices(spec, anatomy, model, source)``: (I kg·m², D N·m·s/rad, K N·m/rad) [7, 7] of the
simulation's anatomy (``sim.anatomy``), the inertia scaled by the subject's mass and squared arm
length relative to the model's (``sim.body.mass``, ``pipeline.arm``'s segment lengths) where
subject.yaml's ``body`` gives them; damping and stiffness stay the model's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import arm
from pipeline.body import AnatomyConfig, BodyConfig
from pipeline.errors import ConfigError
from pipeline.imu.formats import SubjectSpec


def inertia_scale(spec: SubjectSpec, model_mass_kg: float) -> float:
    """The subject's mass over the model's times its squared arm length over the model's (1 where
    subject.yaml gives neither)."""
    body = spec.body
    scale = 1.0
    if body.mass_kg:
        scale *= body.mass_kg / model_mass_kg
    if body.upper_arm_length_m and body.forearm_length_m:
        scale *= ((body.upper_arm_length_m + body.forearm_length_m) / (arm.UPPER_ARM_LENGTH + arm.FOREARM_LENGTH)) ** 2
    return scale


def body_matrices(spec: SubjectSpec, anatomy: AnatomyConfig, model: BodyConfig,
                  source: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(I, D, K) [7, 7] of the subject's arm (module docstring) from ``sim.anatomy`` and
    ``sim.body`` (``model``); ConfigError naming ``source`` for matrices that are not symmetric 7×7."""
    try:
        inertia, damping, stiffness = anatomy.matrices()
    except ValueError as exc:
        raise ConfigError(source, f"sim.anatomy: {exc}") from None
    return inertia * inertia_scale(spec, model.mass), damping, stiffness
