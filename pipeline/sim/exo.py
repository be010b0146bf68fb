"""Cable exoskeleton: actuator layout (``conf/sim/exo/*.yaml``), cable geometry and joint torques.

A cable k runs from its anchor p1 on body A to its attachment p2 on body B (bodies: torso,
upper_arm, forearm, hand; points given in the torso frame T at the zero pose, m), optionally
through guide (via) points on any bodies. It pulls only: tension F ∈ [0, F_max] N along every
straight segment of its path. For a segment from point P (body A) to point Q (body B), the force on
B at Q is F·u with u = (P − Q)/|P − Q| and the reaction −F·u acts on A at P. The generalised
torque on joint j (N·m, joint order ``pipeline.arm.JOINTS``) at pose q is::

    τ_j = Σ_k F_k · M[j, k],
    M[j, k] = Σ_segments a_j · ([B distal to j]·(Q − c_j) × u − [A distal to j]·(P − c_j) × u)

with a_j the joint's unit axis and c_j its centre (shoulder, elbow or wrist centre; never a link's
centre of mass, docs/model.md §8.5), all at the current pose q = q_ref + deviation (``kinematics``).
Equivalently M[j, k] = −∂L_k/∂q_j, L_k the path length (virtual work; the tests check this). A
cable spanning only the elbow exerts no net shoulder torque. End-point shifts (m, in the attachment
body's frame, i.e. T axes at the zero pose) move p2; actuator precision scales the delivered
force: ``torques(M, F, precision) = M · (precision ⊙ F)``.

API (``CableExo(layout, hand_length)``, batched over N poses q [N, 7] rad, shifts [n, 3] or [N, n, 3] m):
``torque_matrix(q, shifts)`` -> M [N, 7, n]; ``cable_points(q, shifts)`` -> p1, p2 [N, n, 3];
``cable_lengths(q, shifts)`` -> [N, n] m (path length); ``joint_positions(q)`` -> [N, 4, 3]
(shoulder, elbow, wrist centres, hand centre of mass); ``evaluate(q, shifts)`` -> ``ExoGeometry``
with all of them from one forward-kinematics pass (the per-step call). ``f_max`` [n] N, ``names``,
``anchor_body`` / ``attachment_body`` [n] (BODIES index).

Straight cables without guides reverse their torque where their line crosses a joint centre: in
the paper's layout the back elbow cable flexes the elbow beyond EFE ≈ 35° (paper_plus guides it
over the olecranon).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.sim.kinematics import (
    BODIES,
    BODY_COL,
    BODY_ORIGIN_ZERO,
    JOINT_BODY,
    MOVES,
    N_COLUMNS,
    BatchedProduct,
    FrameWork,
    axis_coefficients,
    joint_points_coefficients,
    point_coefficients,
)


@dataclass
class ViaConfig:
    """A guide the cable runs through: a point (m, torso frame, zero pose) fixed on a body."""

    body: str
    point: list[float]  # m, torso frame at the zero pose


@dataclass
class CableConfig:
    """One actuator: anchor → guides → attachment (m, torso frame, zero pose) on named bodies; max force N."""

    name: str
    anchor_body: str
    anchor: list[float]  # m
    attachment_body: str
    attachment: list[float]  # m
    f_max: float  # N
    via: list[ViaConfig]  # guides, anchor to attachment (may be empty)


@dataclass
class ExoLayoutConfig:
    """An actuator layout (``sim.exo``: conf/sim/exo/<name>.yaml)."""

    name: str
    cables: list[CableConfig]


@dataclass
class ExoGeometry:
    """Everything the environment needs at a batch of poses (m, torso frame; N·m per N)."""

    matrix: np.ndarray  # [N, 7, n] torque per unit tension
    anchors: np.ndarray  # [N, n, 3] p1
    attachments: np.ndarray  # [N, n, 3] p2 (shifted)
    joints: np.ndarray  # [N, 4, 3] shoulder, elbow, wrist centres, hand centre of mass
    lengths: np.ndarray  # [N, n] m, path length of every cable (anchor → guides → attachment)


def torques(matrix: np.ndarray, forces: np.ndarray, precision: np.ndarray | None = None) -> np.ndarray:
    """Joint torques [N, 7] N·m from M [N, 7, n] (N·m/N) and commanded forces [N, n] N (× precision [N, n] or [n])."""
    f = forces if precision is None else forces * precision
    return np.einsum("njk,nk->nj", matrix, f)


# B = _CROSS · (LEFT ⊗ RIGHT): rows [RIGHT | LEFT × RIGHT | RIGHT] from the 4 × 3 outer product
# (LEFT homogeneous: its fourth component 1 passes RIGHT through).
_CROSS = np.zeros((9, 4, 3))
for _b in range(3):
    _CROSS[_b, 3, _b] = _CROSS[6 + _b, 3, _b] = 1.0
    _CROSS[3 + _b, (_b + 1) % 3, (_b + 2) % 3] = 1.0
    _CROSS[3 + _b, (_b + 2) % 3, (_b + 1) % 3] = -1.0
_CROSS = _CROSS.reshape(9, 12)


class _Work(FrameWork):
    """Buffers and views of ``CableExo`` for N poses (never returned to the caller)."""

    def __init__(self, exo: "CableExo", n: int):
        nc, s, x = exo.n_cables, exo._n_seg, exo._map.shape[0]
        super().__init__(n, extra=nc)
        g = self.frames
        k = s + 7
        # shifts: Δ_k = R_body(k)·shift_k into the extra columns of g, as S^T [n, 14, N]·G
        self.shift_t = np.zeros((nc, N_COLUMNS, n))
        self.shift_product = BatchedProduct(self.shift_t, g[:N_COLUMNS], g[N_COLUMNS : N_COLUMNS + nc])
        self.g_plain = g[:N_COLUMNS].reshape(N_COLUMNS, -1)
        self.g_shifted = g[: N_COLUMNS + nc].reshape(N_COLUMNS + nc, -1)
        self.cols = np.empty((x, 4, n))
        self.cols_flat = self.cols.reshape(x, -1)
        self.points = self.cols[:, 0:3].transpose(2, 0, 1)  # [N, X, 3]
        left, right = self.cols[exo._left], self.cols[exo._right, 0:3]
        self.outer = np.empty((4, 3, k, n))
        self.outer_args = (left.transpose(1, 0, 2)[:, None], right.transpose(1, 0, 2)[None])
        self.outer_flat = self.outer.reshape(12, -1)
        self.pair = np.empty((9, k, n))
        self.pair_flat = self.pair.reshape(9, -1)
        self.lever = np.empty((7, s, n))
        self.lever_product = BatchedProduct(self.pair[0:6, s:].transpose(1, 0, 2), self.pair[3:9, :s], self.lever)
        self.segment = right[:s]  # E_s [S, 3, N]
        self.square = np.empty((s, 3, n))
        self.norm = np.empty((s, n))  # |E_s|, m
        self.norm_b = self.norm[None]
        self.scale = np.empty((7, s, n))
        self.lever_n, self.scale_n = self.lever.transpose(2, 0, 1), self.scale.transpose(2, 0, 1)
        self.joint_points = self.points[:, exo._joints]  # [N, 4, 3] view
        self.per_segment = np.empty(self.lever_n.shape) if exo._sum is not None else None  # M before Σ over segments

class CableExo:
    """Cable geometry and the torque matrix of a layout, batched over N poses.

    Every point, joint centre, joint axis and segment vector the torque matrix needs is linear in
    the chain's frames G (``kinematics.frames``): one matrix product ``W = Λ·G`` gives them all
    (the columns of W below); shifted attachments add ``R_body·shift``. One outer product and one
    matrix product then give every cross product, and one batched 6-vector product the levers::

        W: anchors [n] | LEFT = attachments [n], guides [V], joint centres c_j [7]
                       | RIGHT = segment vectors E_s = Q_s − P_s [S], joint axes a_j [7] | joints [4]
        M[j, s] = −sign[j, s]·(a_j·(Q_s × E_s) + (c_j × a_j)·E_s)/|E_s| = sign·a_j·((Q_s − c_j) × u_s)

    (segment s ends at Q_s = point n + s: the attachment of cable s for s < n, else guide s − n).
    """

    def __init__(self, layout: ExoLayoutConfig, hand_length: float):
        self.layout = layout
        cables = self.layout.cables
        if not cables:
            raise ValueError(f"exo layout '{self.layout.name}' has no cables")
        for c in cables:
            for body in (c.anchor_body, c.attachment_body, *(v.body for v in c.via)):
                if body not in BODIES:
                    raise ValueError(f"exo cable '{c.name}': unknown body '{body}', expected one of {BODIES}")
            if c.anchor_body == c.attachment_body:
                raise ValueError(f"exo cable '{c.name}': anchor and attachment on the same body '{c.anchor_body}'")
            if c.f_max <= 0:
                raise ValueError(f"exo cable '{c.name}': f_max must be > 0 N, got {c.f_max}")
        n = len(cables)
        self.hand_length = hand_length
        self.names = tuple(c.name for c in cables)
        self.f_max = np.array([c.f_max for c in cables], dtype=float)  # [n] N
        self.anchor_body = np.array([BODIES.index(c.anchor_body) for c in cables])
        self.attachment_body = np.array([BODIES.index(c.attachment_body) for c in cables])
        self.anchor_zero = np.array([c.anchor for c in cables], dtype=float)  # [n, 3] m, T, zero pose
        self.attachment_zero = np.array([c.attachment for c in cables], dtype=float)
        self.anchor_local = self.anchor_zero - BODY_ORIGIN_ZERO[self.anchor_body]
        self.attachment_local = self.attachment_zero - BODY_ORIGIN_ZERO[self.attachment_body]

        # Points: anchors [0, n), attachments [n, 2n), then guides; names match the URDF's marker links.
        via = [(k, i, v) for k, c in enumerate(cables) for i, v in enumerate(c.via)]
        via_body = np.array([BODIES.index(v.body) for _, _, v in via], dtype=int)
        via_zero = np.array([v.point for _, _, v in via], dtype=float).reshape(-1, 3)
        self.point_names = (
            [f"cable{k}_anchor" for k in range(n)]
            + [f"cable{k}_attachment" for k in range(n)]
            + [f"cable{k}_via{i}" for k, i, _ in via]
        )
        self.point_body = np.concatenate([self.anchor_body, self.attachment_body, via_body])
        self.point_zero = np.concatenate([self.anchor_zero, self.attachment_zero, via_zero])  # [P, 3]
        self.point_local = self.point_zero - BODY_ORIGIN_ZERO[self.point_body]  # [P, 3] m, in body frames
        # Segments P → Q of every path: first the last one of each cable (Q = its attachment), then
        # the one ending at each guide (Q = guide), so that segment s ends at point n + s.
        paths = [[k] + [2 * n + j for j, (kk, _, _) in enumerate(via) if kk == k] + [n + k] for k in range(n)]
        segments = [(path[-2], path[-1], k) for k, path in enumerate(paths)]
        segments += [(path[i - 1], path[i], k) for k, path in enumerate(paths) for i in range(1, len(path) - 1)]
        segments.sort(key=lambda s: s[1] if s[1] >= 2 * n else s[1] - n)
        self.segments = np.array([s[:2] for s in segments])  # [S, 2] point indices
        self.segment_cable = np.array([s[2] for s in segments])  # [S]
        n_seg = len(segments)
        # [7, S]: +1 where only Q's body is distal to joint j, −1 only P's, else 0 (P × u = Q × u on the line)
        distal_q = MOVES[self.point_body[self.segments[:, 1]]].T  # [7, S]
        distal_p = MOVES[self.point_body[self.segments[:, 0]]].T
        sign = distal_q.astype(float) - distal_p.astype(float)
        self._neg_sign = -sign[:, :, None]  # [7, S, 1]
        self._sum = np.eye(n)[self.segment_cable] if n_seg > n else None  # [S, n] segments → cables

        # The linear map Λ [X, 14] from the frames to the columns of W (class docstring).
        n_pts = len(self.point_body)
        pts = np.stack([point_coefficients(b, p) for b, p in zip(self.point_body, self.point_local)])
        centres = np.stack([point_coefficients(b, np.zeros(3)) for b in JOINT_BODY])
        axes = np.stack([axis_coefficients(j) for j in range(7)])
        e = pts[self.segments[:, 1]] - pts[self.segments[:, 0]]
        k = n_seg + 7
        self._left = slice(n, n + k)
        self._right = slice(n + k, n + 2 * k)
        self._joints = slice(n + 2 * k, n + 2 * k + 4)
        self._n_seg, self._n_points = n_seg, n_pts
        self._map = np.concatenate([pts[:n_pts], centres, e, axes, joint_points_coefficients(hand_length)])
        assert self._map.shape == (self._joints.stop, N_COLUMNS)
        # Δ_k (column N_COLUMNS + k of the frames) moves attachment k and E_k by R_body·shift_k.
        shift_map = np.zeros((len(self._map), n))
        shift_map[self._left.start + np.arange(n), np.arange(n)] = 1.0
        shift_map[self._right.start + np.arange(n), np.arange(n)] = 1.0
        self._map_shifted = np.concatenate([self._map, shift_map], axis=1)
        self._shift_index = (np.repeat(np.arange(n), 3), (BODY_COL[self.attachment_body][:, None] + np.arange(3)).ravel())
        self._work: dict[int, _Work] = {}

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_work": {}}  # scratch buffers are not state

    @property
    def n_cables(self) -> int:
        return len(self.names)

    def _workspace(self, n: int) -> _Work:
        work = self._work.get(n)
        if work is None:
            if len(self._work) >= 8:
                self._work.clear()
            work = self._work[n] = _Work(self, n)
        return work

    def _columns(self, q: np.ndarray, shifts: np.ndarray | None) -> _Work:
        """The workspace with W = w.cols [X, 4, N] computed (class docstring; points homogeneous)."""
        q = np.asarray(q, dtype=float).reshape(-1, 7)
        w = self._workspace(q.shape[0])
        if shifts is not None:
            sh = np.asarray(shifts, dtype=float)
            w.shift_t[self._shift_index] = sh.reshape(-1, 1) if sh.ndim == 2 else sh.reshape(len(q), -1).T
        self._fill_columns(w, q, shifted=shifts is not None)
        return w

    def _fill_columns(self, w: _Work, q: np.ndarray, shifted: bool) -> None:
        """W = w.cols at poses q [N, 7] rad, with the shifts already in ``w.shift_t`` when ``shifted``."""
        w.compute(q)
        if shifted:
            w.shift_product()
            np.matmul(self._map_shifted, w.g_shifted, out=w.cols_flat)
        else:
            np.matmul(self._map, w.g_plain, out=w.cols_flat)

    def _geometry(self, q: np.ndarray, shifts: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, _Work]:
        """(M [N, 7, n], path lengths [N, n] m, the workspace with W)."""
        w = self._columns(q, shifts)
        return (*self._torques(w), w)

    def _torques(self, w: _Work) -> tuple[np.ndarray, np.ndarray]:
        """(M [N, 7, n], path lengths [N, n] m), fresh arrays, from the workspace's W."""
        np.multiply(*w.outer_args, out=w.outer)
        np.matmul(_CROSS, w.outer_flat, out=w.pair_flat)
        w.lever_product()  # lever[j, s] = (a_j, c_j × a_j)·(Q_s × E_s, E_s)
        np.multiply(w.segment, w.segment, out=w.square)
        np.sqrt(np.add.reduce(w.square, axis=1, out=w.norm), out=w.norm)
        np.divide(self._neg_sign, w.norm_b, out=w.scale)
        if self._sum is None:
            matrix = np.multiply(w.lever_n, w.scale_n, out=np.empty(w.lever_n.shape))  # C order, as pickles are
            return matrix, w.norm.T.copy()
        return np.multiply(w.lever_n, w.scale_n, out=w.per_segment) @ self._sum, w.norm.T @ self._sum

    def cable_points(self, q: np.ndarray, shifts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(p1, p2), each [N, n, 3] m in T: anchors and attachments at poses q [N, 7] rad.

        ``shifts`` [n, 3] or [N, n, 3] m move the attachments, in the attachment body's frame.
        """
        pts = self.path_points(q, shifts)
        return pts[:, : self.n_cables], pts[:, self.n_cables : 2 * self.n_cables]

    def path_points(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """[N, P, 3] m: every point of the layout (``point_names`` order: anchors, attachments, guides)."""
        return self._columns(q, shifts).points[:, : self._n_points].copy()

    def cable_lengths(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """[N, n] m: length of every cable's path at poses q [N, 7] rad."""
        return self._geometry(q, shifts)[1]

    def torque_matrix(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """M [N, 7, n] N·m per N of tension: τ = M · F at poses q [N, 7] rad (module docstring)."""
        return self._geometry(q, shifts)[0]

    def evaluate(self, q: np.ndarray, shifts: np.ndarray | None = None) -> ExoGeometry:
        """Torque matrix, cable end points and joint positions at poses q [N, 7] rad from one FK."""
        matrix, lengths, w = self._geometry(q, shifts)
        n = self.n_cables
        ends = w.points[:, : 2 * n].copy()  # [N, 2n, 3]
        return ExoGeometry(matrix, ends[:, :n], ends[:, n:], w.joint_points.copy(), lengths)

    def batch(self, n: int) -> "ExoBatch":
        """N arms of this layout whose attachment shifts are set once per episode (``ExoBatch``)."""
        return ExoBatch(self, n)

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """[N, 4, 3] m in T: shoulder, elbow, wrist centres and the hand's centre of mass."""
        return self._columns(q, None).joint_points.copy()


class ExoBatch:
    """N arms of one layout, each with attachment shifts that stay put between steps.

    The environment's per-step call: ``set_shifts(rows, shifts)`` at a reset writes the shifts
    [len(rows), n, 3] m (attachment body frames) of those arms once; ``step(q)`` at poses q [N, 7]
    rad returns fresh (M [N, 7, n] N·m/N, path lengths [N, n] m, joints [N, 4, 3] m) — the
    numbers ``CableExo.evaluate(q, shifts)`` gives, without rewriting the shifts every step.
    """

    def __init__(self, exo: CableExo, n: int):
        self.exo, self.n = exo, n
        self._work = _Work(exo, n)
        rows, cols = exo._shift_index
        self._shift_rows, self._shift_cols = rows[:, None], cols[:, None]

    def __getstate__(self) -> dict:
        # the workspace is views of its own buffers (they do not survive pickling): keep its shifts only
        return {"exo": self.exo, "n": self.n, "shift_t": self._work.shift_t}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["exo"], state["n"])
        self._work.shift_t[...] = state["shift_t"]

    def set_shifts(self, rows: np.ndarray, shifts: np.ndarray) -> None:
        """Shifts [len(rows), n, 3] m of arms ``rows`` (indices into the batch)."""
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        values = np.asarray(shifts, dtype=float).reshape(len(rows), -1).T  # [3n, len(rows)]
        self._work.shift_t[self._shift_rows, self._shift_cols, rows[None, :]] = values

    def step(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M [N, 7, n], path lengths [N, n] m, joint points [N, 4, 3] m) at poses q [N, 7] rad."""
        w, exo = self._work, self.exo
        exo._fill_columns(w, q, shifted=True)
        matrix, lengths = exo._torques(w)
        return matrix, lengths, w.joint_points.copy()
