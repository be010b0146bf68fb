"""Forward kinematics of the right arm in numpy, batched over N poses (conventions: ``pipeline.arm``).

All positions are metres in the torso frame T (x anterior, y left, z up). Bodies, in chain order
(``BODIES``): torso (fixed), upper arm (moved by SFE, SAA, SEIR about the shoulder centre), forearm
(EFE, FPS about the elbow centre), hand (WFE, WRUD about the wrist centre). Every body frame equals
T in orientation at the zero pose and has its origin at its proximal joint centre, so a point fixed
on a body is given by its torso-frame coordinates at the zero pose.

Joint axes at a pose, unit vectors in T (the chain SFE→SAA→SEIR→EFE→FPS→WFE→WRUD)::

    SFE  −y of T                 SAA  +x after SFE          SEIR −z after SFE·SAA (humerus axis)
    EFE  −y of the upper arm     FPS  +z of the forearm     (R_TU = Ry(−SFE)·Rx(SAA)·Rz(−SEIR),
    WFE  +x of the forearm       WRUD −y after WFE           R_UF = Ry(−EFE)·Rz(FPS), carry 0)

Wrist (not in ``pipeline.arm``): R_FH = Rx(WFE)·Ry(−WRUD); at the zero pose (palm facing the body,
thumb forward) WFE + turns the fingers towards the palm (+y), WRUD + towards the thumb (+x).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.arm import ELBOW_CENTRE_ZERO, FOREARM_LENGTH, SHOULDER_CENTRE, UPPER_ARM_LENGTH, WRIST_CENTRE_ZERO

BODIES: tuple[str, ...] = ("torso", "upper_arm", "forearm", "hand")
#: Index into BODIES of the body each joint moves (with everything distal to it).
JOINT_BODY = np.array([1, 1, 1, 2, 2, 3, 3])
#: Body frame origins at the zero pose, [4, 3] m in T.
BODY_ORIGIN_ZERO = np.stack([np.zeros(3), SHOULDER_CENTRE, ELBOW_CENTRE_ZERO, WRIST_CENTRE_ZERO])
#: Hand length wrist → fingertip, m (not in model-facts; ≈ 0.108 × 1.76 m stature, Winter 2009).
HAND_LENGTH = 0.19
#: Centre of mass from the proximal joint, fraction of segment length (Plagenhoef 1983; model-facts §2).
COM_FRACTION = {"upper_arm": 0.436, "forearm": 0.430, "hand": 0.468}

_EX, _EY, _EZ = np.eye(3)


@dataclass
class BodyConfig:
    """The modelled person: body mass (kg; segment masses are fractions of it) and hand length (m)."""

    mass: float = 81.5
    hand_length: float = HAND_LENGTH


@dataclass
class ArmPose:
    """Body frames and joint axes of N poses, torso frame, m (batch-first views)."""

    rotation: np.ndarray  # [N, 4, 3, 3] body → T, bodies as BODIES
    origin: np.ndarray  # [N, 4, 3] body origins: 0, shoulder, elbow, wrist centre
    axis: np.ndarray  # [N, 7, 3] unit joint axes
    centre: np.ndarray  # [N, 7, 3] joint centres


#: Each joint's axis in the frame it rotates (signs of pipeline.arm; the wrist's as above).
JOINT_AXIS_LOCAL = np.array([-_EY, _EX, -_EZ, -_EY, _EZ, _EX, -_EY])


def _skew(v: np.ndarray) -> np.ndarray:
    """[..., 3, 3] cross-product matrix of v [..., 3]."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([o, -z, y, z, o, -x, -y, x, o], axis=-1).reshape(v.shape[:-1] + (3, 3))


# Each joint's own rotation R_j(θ) (Rodrigues: (I + [e]²) + cos θ·(−[e]²) + sin θ·[e]) has entries
# 0, 1, cos θ_j or ±sin θ_j: _ENTRY picks each of its 9 entries from the rows of the table
# [0, 1, cos q_0…q_6, sin q_0…q_6, −sin q_0…q_6].
_SKEW = _skew(JOINT_AXIS_LOCAL).reshape(7, 9)
_SKEW2 = np.einsum("jab,jbc->jac", _skew(JOINT_AXIS_LOCAL), _skew(JOINT_AXIS_LOCAL)).reshape(7, 9)
_ENTRY = np.zeros((7, 9), dtype=int)
for _j in range(7):
    _ENTRY[_j, np.eye(3).ravel() + _SKEW2[_j] == 1] = 1
    _ENTRY[_j, _SKEW2[_j] == -1] = 2 + _j
    _ENTRY[_j, _SKEW[_j] == 1] = 9 + _j
    _ENTRY[_j, _SKEW[_j] == -1] = 16 + _j
# The joints' rotations are built in the order (SFE, EFE, WFE | SAA, FPS, WRUD | SEIR): the chain is
# R_TU = (R_SFE·R_SAA)·R_SEIR, R_TF = R_TU·(R_EFE·R_FPS), R_TH = R_TF·(R_WFE·R_WRUD), and the three
# bracketed pairs are multiplied in one batched product.
_ENTRY_ORDER = _ENTRY[[0, 3, 5, 1, 4, 6, 2]].ravel()

#: Frames of the linear map (``frames``): [I, R_SFE·R_SAA, R_TU, R_TF, R_TH], 3 columns each.
N_FRAMES = 5
#: Index into the frames of each body's rotation (torso, upper arm, forearm, hand).
BODY_FRAME = np.array([0, 2, 3, 4])
# Joint j's axis is column _AXIS_COL[j] (× _AXIS_SIGN[j]) of frame _AXIS_FRAME[j] (a rotation leaves
# its own axis fixed: SAA's +x is that of R_SFE·R_SAA, WRUD's −y that of R_TH).
_AXIS_FRAME = np.array([0, 1, 2, 2, 3, 3, 4])
_AXIS_COL = np.abs(JOINT_AXIS_LOCAL).argmax(axis=1)
_AXIS_SIGN = JOINT_AXIS_LOCAL.sum(axis=1)


class FrameWork:
    """Reusable buffers of ``frames`` for a batch of N poses (the hot path allocates nothing)."""

    def __init__(self, n: int):
        self.n = n
        self.table = np.empty((23, n))  # [0, 1, cos q, sin q, −sin q]
        self.table[0], self.table[1] = 0.0, 1.0
        self.joint = np.empty((7, 3, 3, n))  # each joint's own rotation, in _ENTRY_ORDER
        self.pairs = np.empty((3, 3, 3, n))  # R_SFE·R_SAA, R_EFE·R_FPS, R_WFE·R_WRUD
        self.prod5 = np.empty((3, 3, 3, 3, n))
        self.prod4 = np.empty((3, 3, 3, n))
        self.frames = np.empty((3, 3 * N_FRAMES, n))
        self.frames[:, 0:3] = np.eye(3)[..., None]


def _matmul33(a: np.ndarray, b: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    """out[..., i, k, N] = Σ_j a[..., i, j, N]·b[..., j, k, N] (component-first 3×3 products)."""
    np.multiply(a[..., :, :, None, :], b[..., None, :, :, :], out=work)
    np.add.reduce(work, axis=-3, out=out)


def frames(q: np.ndarray, work: FrameWork | None = None) -> np.ndarray:
    """The chain's rotations at poses q [N, 7] rad as one array G [3, 15, N], component-first.

    ``G[:, 3f:3f+3, i]`` is frame f of pose i (``N_FRAMES``: I, R_SFE·R_SAA, R_TU, R_TF, R_TH, each
    body → T). Every point, origin and axis of the arm is linear in G (``point_coefficients``,
    ``axis_coefficients``). With ``work`` the result is ``work.frames``, overwritten by the next call.
    """
    qt = np.asarray(q, dtype=float).reshape(-1, 7).T  # [7, N]
    w = work if work is not None and work.n == qt.shape[1] else FrameWork(qt.shape[1])
    t = w.table
    np.cos(qt, out=t[2:9])
    np.sin(qt, out=t[9:16])
    np.negative(t[9:16], out=t[16:23])
    e = w.joint
    np.take(t, _ENTRY_ORDER, axis=0, out=e.reshape(63, -1))
    g = w.frames
    _matmul33(e[0:3], e[3:6], w.pairs, w.prod5)
    g[:, 3:6] = w.pairs[0]
    _matmul33(w.pairs[0], e[6], g[:, 6:9], w.prod4)
    _matmul33(g[:, 6:9], w.pairs[1], g[:, 9:12], w.prod4)
    _matmul33(g[:, 9:12], w.pairs[2], g[:, 12:15], w.prod4)
    return g


def point_coefficients(body: int, local: np.ndarray) -> np.ndarray:
    """λ [15] with p = G·λ (``frames``): the point fixed at ``local`` (m, body frame) on BODIES[body]."""
    lam = np.zeros(3 * N_FRAMES)
    lam[3 * BODY_FRAME[body] : 3 * BODY_FRAME[body] + 3] += local
    if body >= 1:
        lam[0:3] += SHOULDER_CENTRE
    if body >= 2:
        lam[3 * BODY_FRAME[1] + 2] -= UPPER_ARM_LENGTH  # elbow = shoulder − L_u·(R_TU z)
    if body >= 3:
        lam[3 * BODY_FRAME[2] + 2] -= FOREARM_LENGTH  # wrist = elbow − L_f·(R_TF z)
    return lam


def axis_coefficients(joint: int) -> np.ndarray:
    """λ [15] with a_j = G·λ: joint j's unit axis in T."""
    lam = np.zeros(3 * N_FRAMES)
    lam[3 * _AXIS_FRAME[joint] + _AXIS_COL[joint]] = _AXIS_SIGN[joint]
    return lam


_ORIGIN_COEF = np.stack([point_coefficients(b, np.zeros(3)) for b in range(len(BODIES))])  # [4, 15]
_AXIS_COEF = np.stack([axis_coefficients(j) for j in range(7)])  # [7, 15]


def forward_kinematics(q: np.ndarray) -> ArmPose:
    """Body frames and joint axes for joint angles q [N, 7] (or [7]) in rad (batch-first)."""
    g = frames(q)
    rot = g.reshape(3, N_FRAMES, 3, -1)[:, BODY_FRAME].transpose(3, 1, 0, 2)
    origin = np.matmul(_ORIGIN_COEF, g).transpose(2, 1, 0)
    axis = np.matmul(_AXIS_COEF, g).transpose(2, 1, 0)
    return ArmPose(rot, origin, axis, origin[:, JOINT_BODY])


def joint_points_coefficients(hand_length: float = HAND_LENGTH) -> np.ndarray:
    """λ [4, 15]: shoulder, elbow, wrist centres and the hand's centre of mass (``joint_positions``)."""
    hand = point_coefficients(3, np.array([0.0, 0.0, -COM_FRACTION["hand"] * hand_length]))
    return np.concatenate([_ORIGIN_COEF[1:], hand[None]])


def joint_positions(q: np.ndarray, hand_length: float = HAND_LENGTH) -> np.ndarray:
    """[N, 4, 3] m in T: shoulder, elbow and wrist centres, and the hand's centre of mass."""
    return np.matmul(joint_points_coefficients(hand_length), frames(q)).transpose(2, 1, 0)
