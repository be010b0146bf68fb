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
centre of mass, model-facts §8.5), all at the current pose q = q_ref + deviation (``kinematics``).
Equivalently M[j, k] = −∂L_k/∂q_j, L_k the path length (virtual work; the tests check this). A
cable spanning only the elbow exerts no net shoulder torque. End-point shifts (m, in the attachment
body's frame, i.e. T axes at the zero pose) move p2; actuator precision scales the delivered
force: ``torques(M, F, precision) = M · (precision ⊙ F)``.

API (``CableExo(layout)``, batched over N poses q [N, 7] rad, shifts [n, 3] or [N, n, 3] m):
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

from dataclasses import dataclass, field

import numpy as np

from pipeline.sim.kinematics import (
    BODIES,
    BODY_FRAME,
    BODY_ORIGIN_ZERO,
    HAND_LENGTH,
    JOINT_BODY,
    N_FRAMES,
    FrameWork,
    axis_coefficients,
    frames,
    joint_points_coefficients,
    point_coefficients,
)


@dataclass
class ViaConfig:
    """A guide the cable runs through: a point (m, torso frame, zero pose) fixed on a body."""

    body: str = "upper_arm"
    point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class CableConfig:
    """One actuator: anchor → guides → attachment (m, torso frame, zero pose) on named bodies; max force N."""

    name: str = ""
    anchor_body: str = "torso"
    anchor: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    attachment_body: str = "upper_arm"
    attachment: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    f_max: float = 40.0
    via: list[ViaConfig] = field(default_factory=list)


def _paper_cables() -> list[CableConfig]:
    """The seven actuators of Endrei et al. 2025 (model-facts §3)."""
    rows = [
        ("elbow_front", "upper_arm", [0.085, -0.475, 1.05], "forearm", [0.0902, -0.475, 0.5999], 20.0),
        ("elbow_back", "upper_arm", [-0.065, -0.475, 1.05], "forearm", [-0.0598, -0.475, 0.5999], 20.0),
        ("shoulder_front_upper", "torso", [0.15, -0.275, 1.2], "upper_arm", [0.085, -0.475, 1.1], 40.0),
        ("shoulder_back_upper", "torso", [-0.15, -0.275, 1.2], "upper_arm", [-0.065, -0.475, 1.1], 40.0),
        ("shoulder_front_lower", "torso", [0.15, -0.275, 1.0], "upper_arm", [0.085, -0.475, 1.0], 40.0),
        ("shoulder_top", "torso", [0.01, -0.475, 1.39], "upper_arm", [0.01, -0.55, 1.05], 40.0),
        ("shoulder_back_lower", "torso", [-0.15, -0.275, 1.0], "upper_arm", [-0.065, -0.475, 1.0], 40.0),
    ]
    return [CableConfig(n, ab, a, bb, b, f) for n, ab, a, bb, b, f in rows]


@dataclass
class ExoLayoutConfig:
    """An actuator layout; its defaults are the paper's (conf/sim/exo/paper.yaml)."""

    name: str = "paper"
    cables: list[CableConfig] = field(default_factory=_paper_cables)


@dataclass
class ExoGeometry:
    """Everything the environment needs at a batch of poses (m, torso frame; N·m per N)."""

    matrix: np.ndarray  # [N, 7, n] torque per unit tension
    anchors: np.ndarray  # [N, n, 3] p1
    attachments: np.ndarray  # [N, n, 3] p2 (shifted)
    joints: np.ndarray  # [N, 4, 3] shoulder, elbow, wrist centres, hand centre of mass


def torques(matrix: np.ndarray, forces: np.ndarray, precision: np.ndarray | None = None) -> np.ndarray:
    """Joint torques [N, 7] N·m from M [N, 7, n] (N·m/N) and commanded forces [N, n] N (× precision [N, n] or [n])."""
    f = forces if precision is None else forces * precision
    return np.einsum("njk,nk->nj", matrix, f)


class _Work(FrameWork):
    """Scratch buffers of ``CableExo.evaluate`` for N poses (never returned to the caller)."""

    def __init__(self, n: int, n_cables: int, n_seg: int, n_rows: int):
        super().__init__(n)
        w = n_seg + n_rows
        self.frame_per_cable = np.empty((3, n_cables, 3, n))
        self.shift = np.empty((3, n_cables, n))
        self.cross = np.empty((3, w, n))
        self.lever6 = np.empty((2, 3, n_rows, n_seg, n))
        self.square = np.empty((3, n_seg, n))
        self.scale = np.empty((n_rows, n_seg, n))


class CableExo:
    """Cable geometry and the torque matrix of a layout, batched over N poses.

    Every point, joint centre, joint axis and segment vector the torque matrix needs is linear in
    the chain's rotations G (``kinematics.frames``): one matrix product ``W = Λ·G`` gives them all
    (columns of W, below), shifted attachments add ``R_body·shift``; then one batched cross product
    and one 6-vector dot product per (joint, segment) give the levers (module docstring)::

        W columns: anchors [n] | LEFT = attachments [n], guides [V], joint centres c_j [r]
                               | RIGHT = segment vectors D_s = P_s − Q_s [S], joint axes a_j [r] | joints [4]
        LEFT × RIGHT = [Q_s × D_s | c_j × a_j];  M[j, s] = sign·(a_j·(Q_s × D_s) + (c_j × a_j)·D_s)/|D_s|

    (segment s ends at Q_s = attachment s for s < n, else at guide s − n).
    """

    def __init__(self, layout: ExoLayoutConfig | None = None, hand_length: float = HAND_LENGTH):
        self.layout = layout or ExoLayoutConfig()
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
        distal_q = self.point_body[self.segments[:, 1]][None, :] >= JOINT_BODY[:, None]
        distal_p = self.point_body[self.segments[:, 0]][None, :] >= JOINT_BODY[:, None]
        sign = distal_q.astype(float) - distal_p.astype(float)
        rows = np.flatnonzero(np.any(sign != 0, axis=1))  # joints the layout can act on
        self._rows = slice(rows[0], rows[-1] + 1)  # a contiguous superset (sign 0 on rows it adds)
        r = self._rows.stop - self._rows.start
        self._sign = sign[self._rows][:, :, None]  # [r, S, 1]
        self._sum = np.eye(n)[self.segment_cable] if n_seg > n else None  # [S, n] segments → cables

        # The linear map Λ [X, 15] from the frames to the columns of W (class docstring).
        n_pts = len(self.point_body)
        pts = np.stack([point_coefficients(b, p) for b, p in zip(self.point_body, self.point_local)])
        joint_rows = np.arange(self._rows.start, self._rows.stop)
        centres = np.stack([point_coefficients(b, np.zeros(3)) for b in JOINT_BODY[joint_rows]])
        axes = np.stack([axis_coefficients(j) for j in joint_rows])
        d = pts[self.segments[:, 0]] - pts[self.segments[:, 1]]
        self._left = slice(n, n + n_seg + r)
        self._right = slice(self._left.stop, self._left.stop + n_seg + r)
        self._joints = slice(self._right.stop, self._right.stop + 4)
        self._n_seg, self._n_rows, self._n_points = n_seg, r, n_pts
        self._map = np.concatenate([pts[:n_pts], centres, d, axes, joint_points_coefficients(hand_length)])
        self._attachment_frame = BODY_FRAME[self.attachment_body]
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
            work = self._work[n] = _Work(n, self.n_cables, self._n_seg, self._n_rows)
        return work

    def _columns(self, q: np.ndarray, shifts: np.ndarray | None) -> tuple[np.ndarray, _Work]:
        """W [5, X, N] (rows x, y, z, x, y: the last two for the cross product), and the workspace."""
        qt = np.asarray(q, dtype=float)
        w = self._workspace(qt.size // 7)
        g = frames(qt, w)
        n_env, n = g.shape[-1], self.n_cables
        out = np.empty((2, 5, self._map.shape[0], n_env))  # [0]: W, [1]: cross products (levers)
        cols = out[0]
        np.matmul(self._map, g, out=cols[:3])
        if shifts is not None:
            sh = np.asarray(shifts, dtype=float)
            sh = sh[:, :, None] if sh.ndim == 2 else sh.transpose(1, 2, 0)  # [n, 3, N or 1]
            np.take(g.reshape(3, N_FRAMES, 3, n_env), self._attachment_frame, axis=1, out=w.frame_per_cable)
            np.multiply(w.frame_per_cable, sh, out=w.frame_per_cable)
            np.add.reduce(w.frame_per_cable, axis=2, out=w.shift)  # R_body · shift, [3, n, N]
            att, seg = self._left.start, self._right.start
            cols[:3, att : att + n] += w.shift
            cols[:3, seg : seg + n] -= w.shift  # D = P − Q of the last segments
        return out, w

    def _geometry(self, q: np.ndarray, shifts: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(M [N, 7, n], W [5, X, N])."""
        out, w = self._columns(q, shifts)
        cols, left, right, s = out[0], self._left, self._right, self._n_seg
        cols[3:5, left.start : right.stop] = cols[0:2, left.start : right.stop]
        cross = out[1, 0:3, right]
        np.multiply(cols[1:4, left], cols[2:5, right], out=cross)
        np.multiply(cols[2:5, left], cols[1:4, right], out=w.cross)
        np.subtract(cross, w.cross, out=cross)
        pair = out[:, 0:3, right]  # [2, 3, S + r, N]: [D_s | a_j] and [Q_s × D_s | c_j × a_j]
        np.multiply(pair[:, :, s:, None, :], pair[::-1, :, None, :s, :], out=w.lever6)
        lever = np.add.reduce(w.lever6.reshape(6, self._n_rows, s, -1), axis=0)  # [r, S, N]
        d = cols[0:3, right.start : right.start + s]
        np.multiply(d, d, out=w.square)
        np.multiply(np.add.reduce(w.square, axis=0) ** -0.5, self._sign, out=w.scale)
        lever *= w.scale
        matrix = np.zeros((cols.shape[-1], 7, self.n_cables))
        lever_n = lever.transpose(2, 0, 1)
        matrix[:, self._rows] = lever_n if self._sum is None else lever_n @ self._sum
        return matrix, cols

    def cable_points(self, q: np.ndarray, shifts: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(p1, p2), each [N, n, 3] m in T: anchors and attachments at poses q [N, 7] rad.

        ``shifts`` [n, 3] or [N, n, 3] m move the attachments, in the attachment body's frame.
        """
        pts = self.path_points(q, shifts)
        return pts[:, : self.n_cables], pts[:, self.n_cables : 2 * self.n_cables]

    def path_points(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """[N, P, 3] m: every point of the layout (``point_names`` order: anchors, attachments, guides)."""
        return self._columns(q, shifts)[0][0, :3, : self._n_points].transpose(2, 1, 0)

    def cable_lengths(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """[N, n] m: length of every cable's path at poses q [N, 7] rad."""
        cols = self._columns(q, shifts)[0][0]
        d = cols[:3, self._right.start : self._right.start + self._n_seg]
        seg = np.sqrt((d * d).sum(axis=0)).T  # [N, S]
        return seg if self._sum is None else seg @ self._sum

    def torque_matrix(self, q: np.ndarray, shifts: np.ndarray | None = None) -> np.ndarray:
        """M [N, 7, n] N·m per N of tension: τ = M · F at poses q [N, 7] rad (module docstring)."""
        return self._geometry(q, shifts)[0]

    def evaluate(self, q: np.ndarray, shifts: np.ndarray | None = None) -> ExoGeometry:
        """Torque matrix, cable end points and joint positions at poses q [N, 7] rad from one FK."""
        matrix, cols = self._geometry(q, shifts)
        n = self.n_cables
        pts = cols[:3].transpose(2, 1, 0)  # [N, X, 3] views
        return ExoGeometry(matrix, pts[:, :n], pts[:, n : 2 * n], pts[:, self._joints])

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """[N, 4, 3] m in T: shoulder, elbow, wrist centres and the hand's centre of mass."""
        return self._columns(q, None)[0][0, :3, self._joints].transpose(2, 1, 0)
