"""Segment orientations in the shared earth frame, and continuous joint angles from them.

Conventions are pipeline.arm's (sequence, signs, zero pose); this module only chooses, among the
two Euler solutions that describe the same shoulder rotation, the one that keeps the trajectory
inside the joint ranges and continuous. That matters for abduction beyond 90°: the principal
intrinsic-YXZ solution keeps SAA in [-90°, 90°] and would turn SAA = -150° into
(SFE ± 180°, SAA = -30°, SEIR ± 180°).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.arm import JOINT_RANGE_DEG, elbow_angles, shoulder_angles

_SHOULDER_RANGE = np.deg2rad(np.array([JOINT_RANGE_DEG[j] for j in ("SFE", "SAA", "SEIR")]))


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def segment_in_earth(r_es: Rotation, r_gs: Rotation, psi: np.ndarray) -> Rotation:
    """R_EG(t) = Rz(-ψ(t)) · R_{E_s S}(t) · R_SG: a segment in the shared earth frame.

    r_es: filter orientation (sensor -> its own earth frame) [N]; r_gs: mounting (sensor -> segment);
    psi: [N] heading of the filter's earth frame in the shared one, rad (calibration.heading).
    """
    return Rotation.from_rotvec(np.outer(-np.asarray(psi, float), [0.0, 0.0, 1.0])) * r_es * r_gs.inv()


def _range_violation(angles: np.ndarray) -> np.ndarray:
    lo, hi = _SHOULDER_RANGE[:, 0], _SHOULDER_RANGE[:, 1]
    return (np.clip(lo - angles, 0, None) + np.clip(angles - hi, 0, None)).sum(axis=-1)


def continuous_shoulder_angles(r_tu: Rotation) -> np.ndarray:
    """(SFE, SAA, SEIR) in rad [N, 3] on a continuous branch, preferring the joint ranges."""
    a = shoulder_angles(r_tu)
    b = _wrap(np.stack([a[:, 0] - np.pi, np.pi - a[:, 1], a[:, 2] - np.pi], axis=1))
    va, vb = _range_violation(a), _range_violation(b)
    out = np.empty_like(a)
    prev = None
    for i in range(len(a)):
        cost_a, cost_b = 10.0 * va[i], 10.0 * vb[i]
        if prev is not None:
            cost_a += np.abs(_wrap(a[i] - prev)).sum()
            cost_b += np.abs(_wrap(b[i] - prev)).sum()
        prev = out[i] = a[i] if cost_a <= cost_b else b[i]
    return np.unwrap(out, axis=0)


def arm_angles(r_et: Rotation, r_eu: Rotation, r_ef: Rotation) -> np.ndarray:
    """[N, 5] rad: SFE, SAA, SEIR (torso -> upper arm), EFE, FPS (upper arm -> forearm)."""
    r_tu = r_et.inv() * r_eu
    r_uf = r_eu.inv() * r_ef
    shoulder = continuous_shoulder_angles(r_tu)
    elbow = np.unwrap(elbow_angles(r_uf)[:, :2], axis=0)
    return np.concatenate([shoulder, elbow], axis=1)
