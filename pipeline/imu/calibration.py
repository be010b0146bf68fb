"""Sensor-to-segment calibration: where each IMU sits on its segment, and where "forward" is.

Frames: S sensor, G segment (torso T, upper arm U, forearm F; pipeline.arm), E_s the earth frame of
sensor s's orientation filter (z up; heading arbitrary without magnetometer). A rotation R_AB maps
vectors from frame B into frame A: v_G = R_GS · v_S. Angles in rad unless a name says _deg.

Calibration pose. Every recording is taken to start (and, for drift correction, end) with about a
second at rest in the subject's calibration pose: subject.yaml ``calibration_pose`` (joint angles
in degrees; default the zero pose of pipeline.arm: torso upright, arm hanging, elbow extended,
forearm neutral with the palm facing the body) and, per movement, ``calibration_pose_overrides``
(e.g. shoulder_rotation starting with the elbow at 90°). The static windows are found from the
gyros (every sensor's |ω − bias| below a threshold, at most ``static_max_s``).

The building blocks, used by pipeline.imu.reference:

* tilt (``align_tilt``): the filter's up in the sensor frame at rest must be the segment's up in
  the pose; the nominal mounting is turned by the smallest rotation that makes it so. Gravity fixes
  two of the three degrees of freedom of R_GS; the rotation about the vertical stays unknown.
* heading (``heading``, ``heading_track``): the rotation about earth z that turns a segment's
  filter orientation at rest onto its orientation in the pose brings the filter's earth frame onto
  the subject's (x forward). Without magnetometer the heading drifts (the vertical gyro bias is
  unobservable at rest); where the recording also ends at rest the heading found there is
  interpolated linearly in time, which removes the drift of a constant bias error.
* forward (``axial_angle``): the angle about the vertical that nothing static reveals. Shoulder
  flexion turns the upper arm (and the nearly straight forearm) about the torso's −y axis whatever
  the arm's axial rotation (``FORWARD_AXES``), so the angle that best turns the torso-frame rate of
  the flexion recordings onto −y, in least squares, is the missing rotation. The elbow gives the
  forearm's: its carrying angle stays zero (pipeline.arm: R_UF = Ry(−EFE)·Rx(carry)·Rz(FPS)).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.arm import segment_rotations

#: Torso-frame axis about which each protocol movement turns the arm, signed so that the movement's
#: main rotation is positive: shoulder flexion (+SFE) turns the upper arm (and the nearly straight
#: forearm) about the torso's -y axis, whatever the arm's axial rotation. Abduction is left out: it
#: is rarely done in the pure frontal plane (scaption), which would bias the fit.
FORWARD_AXES: dict[str, tuple[float, float, float]] = {"shoulder_flexion": (0.0, -1.0, 0.0)}

@dataclasses.dataclass
class CalibrationConfig:
    """``reference.calibration`` in params.yaml: static-window detection and calibration switches."""

    static_max_s: float  # longest static window used at each end of a recording, s
    static_min_s: float  # shorter windows are not trusted (end pose: drift correction off), s
    static_gyro_rad_s: float  # |gyro - bias| below this counts as static, rad/s
    functional: bool  # find "forward" from the plane of shoulder flexion (FORWARD_AXES)
    max_axial_deg: float  # the functional correction is kept within this, deg
    outlier_deg: float  # a take whose mounting differs more from the others' is left out, deg
    drift_correction: bool  # interpolate heading between start and end static poses


@dataclasses.dataclass(frozen=True)
class SensorCalibration:
    """R_GS of one sensor and how it was found (angles in degrees)."""

    segment: str
    r_gs: Rotation
    correction_deg: float  # angle of the rotation from the nominal mounting to r_gs
    axial_correction_deg: float  # of which the functional rotation about the segment's up axis
    functional_samples: int  # samples that informed the axial angle (0: none fitted)

    def as_dict(self) -> dict:
        w = self.r_gs.as_quat(scalar_first=True)
        return {
            "mounting_wxyz": [round(float(x), 6) for x in w],
            "correction_deg": round(self.correction_deg, 3),
            "axial_correction_deg": round(self.axial_correction_deg, 3),
            "functional_samples": self.functional_samples,
        }


def pose_rotations(pose_deg: dict[str, float]) -> dict[str, Rotation]:
    """Segment orientations R_TG (torso frame) of a pose given as joint angles in degrees."""
    q = np.zeros(7)
    order = ("SFE", "SAA", "SEIR", "EFE", "FPS")
    for i, name in enumerate(order):
        q[i] = np.deg2rad(pose_deg.get(name, 0.0))
    r_tu, r_tf = segment_rotations(q)
    return {"torso": Rotation.identity(), "upper_arm": r_tu[0], "forearm": r_tf[0]}


def static_window(still: np.ndarray, rate_hz: float, max_s: float, from_end: bool = False) -> slice:
    """The longest run of ``still`` samples at the start (or end) of a recording, capped at max_s.

    Returns an empty slice where the first (last) sample is not still.
    """
    n_max = max(1, int(round(max_s * rate_hz)))
    seq = still[::-1] if from_end else still
    moving = np.flatnonzero(~seq[:n_max])
    n = int(moving[0]) if moving.size else min(n_max, seq.size)
    if from_end:
        return slice(still.size - n, still.size)
    return slice(0, n)


def smallest_rotation(a: np.ndarray, b: np.ndarray) -> Rotation:
    """The rotation of least angle that turns unit direction a onto b."""
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return Rotation.identity()
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return Rotation.from_rotvec(np.pi * perp / np.linalg.norm(perp))
    return Rotation.from_rotvec(axis / s * np.arctan2(s, c))


def align_tilt(r_gs_nominal: Rotation, up_sensor: np.ndarray, up_segment: np.ndarray) -> Rotation:
    """Correct the nominal R_GS so that it maps the measured up (sensor frame) onto up_segment."""
    predicted = r_gs_nominal.apply(up_sensor)
    return smallest_rotation(predicted, up_segment) * r_gs_nominal


def axial_angle(
    omega_g: np.ndarray,
    axes_g: np.ndarray,
    up_g: np.ndarray,
    prefer_small: bool = True,
    max_deg: float = 90.0,
    dt: float | None = None,
) -> float:
    """Rotation ε (rad) about up_g that best turns segment-frame rates onto the expected axes.

    Minimises Σ_i |a_i × Rot(up_g, ε) ω_i|² (ω_i, a_i: rows of omega_g [N, 3] in rad/s and of
    unit axes_g [N, 3]). The fit cannot tell ε from ε + π when a ⊥ up; ``prefer_small`` takes the
    one nearer 0 (a nominal mounting is known) and clips it to ±max_deg, otherwise the one with the
    positive mean of the integrated rotation about a (the movement's main rotation is positive).
    """
    v = up_g / np.linalg.norm(up_g)
    par = omega_g @ v
    perp = omega_g - np.outer(par, v)
    p = (axes_g @ v) * par
    c = np.einsum("ij,ij->i", axes_g, perp)
    s = np.einsum("ij,ij->i", axes_g, np.cross(v, perp))
    # f(ε) = Σ (p + c cos ε + s sin ε)²: maximise the component along the axis.
    grid = np.deg2rad(np.arange(-180.0, 180.0, 0.25))
    proj = p[None, :] + np.outer(np.cos(grid), c) + np.outer(np.sin(grid), s)
    score = np.einsum("gi,gi->g", proj, proj)
    # Refine the best grid point by a parabola through its neighbours.
    k = int(np.argmax(score))
    f0, fm, fp = score[k], score[k - 1], score[(k + 1) % grid.size]
    denom = fm - 2 * f0 + fp
    step = grid[1] - grid[0]
    eps = grid[k] + (0.5 * (fm - fp) / denom * step if denom < 0 else 0.0)
    candidates = np.array([eps, eps + np.pi])
    candidates = (candidates + np.pi) % (2 * np.pi) - np.pi
    if prefer_small:
        best = candidates[np.argmin(np.abs(candidates))]
        return float(np.clip(best, -np.deg2rad(max_deg), np.deg2rad(max_deg)))
    dt = 1.0 if dt is None else dt
    signs = []
    for e in candidates:
        along = p + c * np.cos(e) + s * np.sin(e)
        signs.append(np.mean(np.cumsum(along) * dt))
    return float(candidates[int(np.argmax(signs))])


def heading(r_es_g: Rotation, r_tg_pose: Rotation) -> float:
    """Angle ψ (rad) about earth z that best turns the pose R_TG onto the filter's R_{E_s G}.

    R_{E_s G} ≈ Rz(ψ) · R_TG_pose; ψ is the best fit in the Frobenius sense (a single rotation).
    """
    m = (r_es_g * r_tg_pose.inv()).as_matrix().reshape(-1, 3, 3).mean(axis=0)
    return float(np.arctan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1]))


def heading_track(t: np.ndarray, t_start: float, psi_start: float, t_end: float | None, psi_end: float | None) -> np.ndarray:
    """Heading ψ(t) in rad: constant, or the line through the start and end windows' headings
    (at their mid-times, s) — a constant vertical gyro-bias error drifts the heading linearly."""
    if t_end is None or psi_end is None or t_end <= t_start:
        return np.full(t.shape, psi_start)
    d = (psi_end - psi_start + np.pi) % (2 * np.pi) - np.pi
    return psi_start + d * (t - t_start) / (t_end - t_start)

