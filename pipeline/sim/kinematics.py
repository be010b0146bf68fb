"""Forward kinematics of the right arm in numpy, batched over N poses (conventions: ``pipeline.arm``).

All positions are metres in the torso frame T (x anterior, y left, z up). Bodies, in chain order
(``BODIES``): torso (fixed), upper arm (moved by SFE, SAA, SEIR about the shoulder centre), forearm
(EFE, FPS about the elbow centre), hand (WFE, WRUD about the wrist centre), and the forearm cuff: a
ring on a bearing around the forearm that follows EFE but not FPS (what a cable attached to it
pulls on exerts no pronation/supination torque). Every body frame equals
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

BODIES: tuple[str, ...] = ("torso", "upper_arm", "forearm", "hand", "forearm_cuff")
#: Index into BODIES of the segment each joint moves first (whose origin is the joint's centre).
JOINT_BODY = np.array([1, 1, 1, 2, 2, 3, 3])
#: MOVES[b, j]: body b moves with joint j (b is distal to j). The cuff follows the chain up to EFE.
MOVES = np.array([[b >= JOINT_BODY[j] for j in range(7)] for b in range(4)] + [[True] * 4 + [False] * 3])
#: The bodies a cable pulling on the forearm may be attached to (forearm, cuff).
FOREARM_BODIES = (2, 4)
#: Segments from the shoulder to each body's origin (0 torso, 1 shoulder, 2 elbow, 3 wrist).
_ORIGIN_DEPTH = (0, 1, 2, 3, 2)
#: Body frame origins at the zero pose, [5, 3] m in T.
BODY_ORIGIN_ZERO = np.stack([np.zeros(3), SHOULDER_CENTRE, ELBOW_CENTRE_ZERO, WRIST_CENTRE_ZERO, ELBOW_CENTRE_ZERO])
#: Centre of mass from the proximal joint, fraction of segment length (Plagenhoef 1983; docs/model.md §2).
COM_FRACTION = {"upper_arm": 0.436, "forearm": 0.430, "hand": 0.468}

_EX, _EY, _EZ = np.eye(3)


@dataclass
class ArmPose:
    """Body frames and joint axes of N poses, torso frame, m (batch-first views)."""

    rotation: np.ndarray  # [N, 5, 3, 3] body → T, bodies as BODIES
    origin: np.ndarray  # [N, 5, 3] body origins: 0, shoulder, elbow, wrist centre, elbow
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
#: G's first columns (``frames``): a homogeneous identity [0, 4) (column 3: the constant 1), SAA's
#: axis (4), then R_TU, R_TC, R_TF, R_TH (body → T, 3 columns each; C the cuff). Points, axes and
#: segment vectors of the arm are linear in these columns.
N_COLUMNS = 17
ONE = 3
SAA_AXIS_COL = 4
#: First column of each body's rotation (torso: the identity, upper arm, forearm, hand, cuff).
BODY_COL = np.array([0, 5, 11, 14, 8])
# Joint j's axis is column _AXIS_COL[j] (× _AXIS_SIGN[j]) of the rotation starting at column
# _AXIS_FRAME_COL[j] (a rotation leaves its own axis fixed; SAA's +x is that of R_SFE·R_SAA).
_AXIS_FRAME_COL = np.array([0, SAA_AXIS_COL, 5, 5, 11, 11, 14])
_AXIS_COL = np.abs(JOINT_AXIS_LOCAL).argmax(axis=1)
_AXIS_SIGN = JOINT_AXIS_LOCAL.sum(axis=1)
#: Up to this many poses small matrix products go to np.matmul (call overhead rules), above it to
#: broadcasting over the batch axis (np.matmul loops over tiny matrices one by one).
MATMUL_MAX_BATCH = 8


class BatchedProduct:
    """``out = a·b`` for stacks of small matrices with the batch axis last, on fixed views.

    a [..., I, J, N], b [..., J, K, N], out [..., I, K, N] (broadcasting over the leading axes);
    call it after writing a and b.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, out: np.ndarray):
        if out.shape[-1] <= MATMUL_MAX_BATCH:
            self._args = tuple(np.moveaxis(x, -1, 0) for x in (a, b, out))
            self._work = None
        else:
            self._a, self._b, self._out = a[..., :, :, None, :], b[..., None, :, :, :], out
            self._work = np.empty(np.broadcast_shapes(self._a.shape, self._b.shape))

    def __call__(self) -> None:
        if self._work is None:
            a, b, out = self._args
            np.matmul(a, b, out=out)
        else:
            np.multiply(self._a, self._b, out=self._work)
            np.add.reduce(self._work, axis=-3, out=self._out)


def _blocks(g: np.ndarray, cols: list[int]) -> np.ndarray:
    """[p, 3, 3, N] view of the 3×3 blocks g[c : c + 3, 0:3] at columns ``cols`` (uniform step)."""
    step = cols[1] - cols[0] if len(cols) > 1 else 3
    assert all(b - a == step for a, b in zip(cols, cols[1:]))
    sc, si, sn = g.strides
    return np.lib.stride_tricks.as_strided(g[cols[0]:], (len(cols), 3, 3, g.shape[-1]), (step * sc, sc, si, sn))


class FrameWork:
    """Buffers and views of ``frames`` for N poses (the hot path allocates nothing).

    ``frames`` [C, 4, N]: the first ``N_COLUMNS`` columns are G, then ``extra`` columns for the
    caller, then scratch: the joints' own rotations and the chain's partial products, stored
    transposed (a 3×3 block g[c : c + 3, 0:3, i] is R^T), so that (R_a·R_b)^T = R_b^T·R_a^T::

        (R_SFE·R_SAA, R_EFE·R_FPS, R_WFE·R_WRUD)^T      one batched product of the joints' pairs
        R_TU^T = R_SEIR^T·(R_SFE·R_SAA)^T,  (R_EFE·R_FPS·R_WFE·R_WRUD)^T      one batched product
        R_TC^T, R_TF^T, R_TH^T = R_EFE^T·R_TU^T, (R_EFE·R_FPS)^T·R_TU^T, (R_EFE·…·R_WRUD)^T·R_TU^T  one
    """

    def __init__(self, n: int, extra: int = 0):
        self.n = n
        self.table = np.empty((23, n))  # [0, 1, cos q, sin q, −sin q]
        self.table[0], self.table[1] = 0.0, 1.0
        self._cos, self._sin, self._minus_sin = self.table[2:9], self.table[9:16], self.table[16:23]
        base = N_COLUMNS + extra
        pair_a, pair_b, pairs = [base, base + 3, base + 6], [base + 9, base + 12, base + 15], [base + 18, base + 21, base + 24]
        seir, wrist = base + 27, base + 30  # R_SEIR^T; (R_EFE·…·R_WRUD)^T
        self.frames = g = np.zeros((base + 33, 4, n))
        # Every entry of g that is not a product comes from the table in one np.take.
        src = np.zeros((g.shape[0], 4), dtype=int)
        src[0:4] = np.eye(4, dtype=int)  # table row 1 is 1, row 0 is 0
        src[SAA_AXIS_COL, 0:3] = [2, 0, 9]  # R_SFE·R_SAA x = Ry(−SFE)·x = (cos SFE, 0, sin SFE)
        entry_t = _ENTRY.reshape(7, 3, 3).transpose(0, 2, 1)  # each joint's rotation, transposed
        for joint, col in zip((1, 4, 6, 0, 3, 5, 2), pair_a + pair_b + [seir]):
            src[col : col + 3, 0:3] = entry_t[joint]
        self._source = src.ravel()
        self._frames_flat = g.reshape(-1, n)
        # (R_SFE·R_SAA, R_EFE·R_FPS, R_WFE·R_WRUD)^T = (R_SAA, R_FPS, R_WRUD)^T·(R_SFE, R_EFE, R_WFE)^T
        self._products = [
            BatchedProduct(_blocks(g, pair_a), _blocks(g, pair_b), _blocks(g, pairs)),
            BatchedProduct(_blocks(g, [pairs[2], seir])[::-1], _blocks(g, pairs[0:2]), _blocks(g, [5, wrist])),
            # R_TC^T, R_TF^T, R_TH^T = (R_EFE, R_EFE·R_FPS, R_EFE·…·R_WRUD)^T·R_TU^T
            BatchedProduct(_blocks(g, [pair_b[1], pairs[1], wrist]), _blocks(g, [5]), _blocks(g, [8, 11, 14])),
        ]

    def compute(self, q: np.ndarray) -> np.ndarray:
        """``frames`` at poses q [N, 7] rad (see ``frames``)."""
        qt = q.T
        np.cos(qt, out=self._cos)
        np.sin(qt, out=self._sin)
        np.negative(self._sin, out=self._minus_sin)
        np.take(self.table, self._source, axis=0, out=self._frames_flat, mode="clip")  # unbuffered: indices are valid
        self._products[0]()
        self._products[1]()
        self._products[2]()
        return self.frames


def frames(q: np.ndarray, work: FrameWork | None = None) -> np.ndarray:
    """The chain's frames at poses q [N, 7] rad: G = result[:N_COLUMNS], [17, 4, N], batch axis last.

    Per pose, G[:, :, i] is the transpose of the 4×17 matrix [I₄ | R_SFE·R_SAA·x | R_TU | R_TC | R_TF | R_TH]
    (rotations body → T, a fourth row of zeros under them). Every point (homogeneous: fourth
    component 1), origin, axis and segment vector of the arm is v = Σ_c λ_c·G[c] for constant
    λ [17] (``point_coefficients``, ``axis_coefficients``), so one matrix product maps the frames to
    all of them. With ``work`` (N poses) the result is its buffer, overwritten by the next call.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 7)
    w = work if work is not None and work.n == q.shape[0] else FrameWork(q.shape[0])
    return w.compute(q)


def point_coefficients(body: int, local: np.ndarray) -> np.ndarray:
    """λ [17] with p = Σ λ_c·G[c] (``frames``): the point fixed at ``local`` (m, body frame) on BODIES[body]."""
    lam = np.zeros(N_COLUMNS)
    lam[ONE] = 1.0
    lam[BODY_COL[body] : BODY_COL[body] + 3] += local
    depth = _ORIGIN_DEPTH[body]
    if depth >= 1:
        lam[0:3] += SHOULDER_CENTRE
    if depth >= 2:
        lam[BODY_COL[1] + 2] -= UPPER_ARM_LENGTH  # elbow = shoulder − L_u·(R_TU z)
    if depth >= 3:
        lam[BODY_COL[2] + 2] -= FOREARM_LENGTH  # wrist = elbow − L_f·(R_TF z)
    return lam


def axis_coefficients(joint: int) -> np.ndarray:
    """λ [17] with a_j = Σ λ_c·G[c]: joint j's unit axis in T (a direction: fourth component 0)."""
    lam = np.zeros(N_COLUMNS)
    lam[_AXIS_FRAME_COL[joint] + _AXIS_COL[joint] * (joint != 1)] = _AXIS_SIGN[joint]
    return lam


def apply_coefficients(lam: np.ndarray, g: np.ndarray) -> np.ndarray:
    """[X, 4, N]: the vectors of coefficients λ [X, 14] at frames G (one matrix product)."""
    return (lam @ g[:N_COLUMNS].reshape(N_COLUMNS, -1)).reshape(lam.shape[0], 4, -1)


_ORIGIN_COEF = np.stack([point_coefficients(b, np.zeros(3)) for b in range(len(BODIES))])  # [4, 14]
_AXIS_COEF = np.stack([axis_coefficients(j) for j in range(7)])  # [7, 14]


def forward_kinematics(q: np.ndarray) -> ArmPose:
    """Body frames and joint axes for joint angles q [N, 7] (or [7]) in rad (batch-first)."""
    g = frames(q)
    rot = np.stack([g[c : c + 3, 0:3].transpose(2, 1, 0) for c in BODY_COL], axis=1)
    origin = apply_coefficients(_ORIGIN_COEF, g)[:, 0:3].transpose(2, 0, 1)
    axis = apply_coefficients(_AXIS_COEF, g)[:, 0:3].transpose(2, 0, 1)
    return ArmPose(rot, origin, axis, origin[:, JOINT_BODY])


def joint_points_coefficients(hand_length: float) -> np.ndarray:
    """λ [4, 14]: shoulder, elbow, wrist centres and the hand's centre of mass (``joint_positions``)."""
    hand = point_coefficients(3, np.array([0.0, 0.0, -COM_FRACTION["hand"] * hand_length]))
    return np.concatenate([_ORIGIN_COEF[1:4], hand[None]])


def joint_positions(q: np.ndarray, hand_length: float) -> np.ndarray:
    """[N, 4, 3] m in T: shoulder, elbow and wrist centres, and the hand's centre of mass."""
    return apply_coefficients(joint_points_coefficients(hand_length), frames(q))[:, 0:3].transpose(2, 0, 1)
