"""Batch driver: one recording of one sensor through ``OrientationEKF``."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.imu.ekf import FusionConfig, OrientationEKF, detect_rest
from pipeline.imu.smoother import smooth_recording


def fuse_recording(
    acc: np.ndarray, gyr: np.ndarray, mag: np.ndarray | None, rate_hz: float, cfg: FusionConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Orientation of one sensor over one recording.

    ``acc`` [N, 3] m/s² (specific force), ``gyr`` [N, 3] rad/s, ``mag`` [N, 3] µT or None, all in the
    sensor frame at ``rate_hz``. Returns ``quats`` [N, 4] (w, x, y, z; sensor → earth, z up, ENU
    when the magnetometer is used), ``bias`` [N, 3] rad/s (sensor frame) and ``std`` [N, 3] rad (1σ
    orientation error about earth x, y, z, from the covariance of the latest correction).
    A fresh filter starts at the first sample (inclination from it, heading from its field or 0);
    its rest phases come from ``detect_rest`` over the whole recording.
    With ``cfg.smoother == "rts"`` the outputs are the fixed-interval smoother's (every sample uses
    the whole recording; ``std`` is then the smoothed 1σ); with ``"none"`` the causal filter's.
    """
    acc = np.asarray(acc, dtype=float)
    gyr = np.asarray(gyr, dtype=float)
    n = len(acc)
    if acc.shape != (n, 3) or gyr.shape != (n, 3):
        raise ValueError(f"acc and gyr must be [N, 3], got {acc.shape} and {gyr.shape}")
    use_mag = mag is not None and cfg.use_magnetometer
    mags = np.asarray(mag, dtype=float).tolist() if use_mag else [None] * n
    if use_mag and len(mags) != n:
        raise ValueError(f"mag must be [N, 3] like acc, got {np.shape(mag)}")

    ekf = OrientationEKF(cfg, rate_hz, record_knots=cfg.smoother == "rts")
    rest = detect_rest(gyr, acc, rate_hz, cfg).tolist()
    quats, bias, var = [], [], []
    step = ekf.step
    for g, a, m, r in zip(gyr.tolist(), acc.tolist(), mags, rest):
        step(g, a, m, r)
        quats.append(ekf.q)
        bias.append(tuple(ekf.b))
        var.append(ekf.var)
    out = np.array(quats).reshape(n, 4), np.array(bias).reshape(n, 3), np.sqrt(np.array(var)).reshape(n, 3)
    if ekf.knots is not None:
        out = smooth_recording(*out, ekf.knots, ekf.k, ekf.dt)
    return out


def orientation_errors(q_est: np.ndarray, q_ref: np.ndarray) -> dict[str, np.ndarray]:
    """Per-sample errors in rad of ``q_est`` against ``q_ref`` (both [N, 4] w, x, y, z, sensor → earth).

    The error quaternion is taken in the earth frame, ``q_err = q_est ⊗ q_ref⁻¹`` (the BROAD
    benchmark's definition): ``total = 2·acos|w|``, ``heading = 2·atan|z/w|`` (about earth z),
    ``inclination = 2·acos√(w² + z²)`` (the rest).
    """
    def rot(q: np.ndarray) -> Rotation:
        return Rotation.from_quat(np.asarray(q, dtype=float)[:, [1, 2, 3, 0]])

    x, y, z, w = (rot(q_est) * rot(q_ref).inv()).as_quat().T
    w, z = np.abs(w), np.abs(z)
    return {
        "total": 2 * np.arccos(np.clip(w, 0.0, 1.0)),
        "heading": 2 * np.arctan2(z, w),
        "inclination": 2 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0)),
    }
