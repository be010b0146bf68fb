"""The arm and exoskeleton in pybullet (DIRECT mode, no GUI): link frames and software rendering.

``ArmScene(exo, body)`` loads the URDF of ``pipeline.sim.urdf`` into its own pybullet client. The
simulator's dynamics do not run in pybullet (the anatomy model does, ``pipeline.sim.anatomy``);
pybullet checks the numpy kinematics (``link_frame``, ``path_points``) and draws frames:
``render(q, forces, width, height, camera)`` returns RGB uint8 [H, W, 3] from pybullet's CPU
renderer (ER_TINY_RENDERER), every cable segment drawn as a line, its colour ``cable_colours`` of
its force (grey at 0, yellow at F_max/2, red at F_max), hidden where the arm or torso is in front
of it. ``ArmScene(..., show_exo=False)`` draws the bare arm (no markers, no cables).
``fit_camera(points, aspect)`` frames a set of points; ``BulletRenderer(physics_config)`` is the
environment's lazy wrapper: ``render(q, forces, shifts)``, ``close()``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet

from pipeline.arm import JOINTS
from pipeline.body import BodyConfig
from pipeline.sim.exo import CableExo
from pipeline.sim.physics import PhysicsConfig
from pipeline.sim.urdf import build_urdf

#: Camera: front-right of the person, looking at the right arm (m, torso frame).
CAMERA_EYE = (1.5, -2.3, 1.45)
CAMERA_TARGET = (0.1, -0.4, 0.9)
CAMERA_FOV_DEG = 38.0
#: Cable colour at force / F_max = 0, 0.5, 1 (linear between).
CABLE_RAMP_RGB = np.array([[140.0, 140.0, 140.0], [245.0, 190.0, 0.0], [225.0, 15.0, 15.0]])


class Camera(NamedTuple):
    """A pinhole camera: eye and target (m, torso frame), vertical field of view (deg), z up."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float


DEFAULT_CAMERA = Camera(CAMERA_EYE, CAMERA_TARGET, CAMERA_FOV_DEG)


def cable_colours(level: np.ndarray) -> np.ndarray:
    """RGB uint8 [..., 3] of cables at force / F_max ``level`` (clipped to [0, 1]): ``CABLE_RAMP_RGB``."""
    x = np.clip(np.asarray(level, dtype=float), 0.0, 1.0)[..., None] * (len(CABLE_RAMP_RGB) - 1)
    i = np.minimum(x.astype(int), len(CABLE_RAMP_RGB) - 2)
    rgb = CABLE_RAMP_RGB[i[..., 0]] + (x - i) * (CABLE_RAMP_RGB[i[..., 0] + 1] - CABLE_RAMP_RGB[i[..., 0]])
    return np.round(rgb).astype(np.uint8)


def fit_camera(points: np.ndarray, aspect: float, fov_deg: float = 30.0, margin: float = 0.15) -> Camera:
    """A camera looking along the default view direction whose image (width / height ``aspect``)
    holds every point of ``points`` [M, 3] (m, torso frame) with ``margin`` m around them."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    forward = np.subtract(CAMERA_TARGET, CAMERA_EYE)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    local = pts @ np.stack([right, up, forward]).T  # image-plane x, y and depth, m
    lo, hi = local.min(axis=0) - margin, local.max(axis=0) + margin
    centre = (lo + hi) / 2
    tan_v = np.tan(np.radians(fov_deg) / 2)
    # distance from the camera to the nearest depth that fits both half-extents in the field
    near = max((hi[1] - lo[1]) / 2 / tan_v, (hi[0] - lo[0]) / 2 / (tan_v * aspect))
    target = np.stack([right, up, forward]).T @ np.array([centre[0], centre[1], lo[2]])
    eye = target - forward * near
    return Camera(tuple(eye), tuple(target + forward * (centre[2] - lo[2])), fov_deg)


class ArmScene:
    """One pybullet DIRECT client holding the arm (close() or use as a context manager)."""

    def __init__(
        self,
        exo: CableExo,
        body: BodyConfig,
        shifts: np.ndarray | None = None,
        show_exo: bool = True,
    ):
        self.exo = exo
        self.show_exo = show_exo
        self.client = pybullet.connect(pybullet.DIRECT)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "arm_exo.urdf"
            path.write_text(build_urdf(self.exo, body, shifts))
            self.robot = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=self.client)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"torso": -1}
        for i in range(pybullet.getNumJoints(self.robot, physicsClientId=self.client)):
            info = pybullet.getJointInfo(self.robot, i, physicsClientId=self.client)
            self.joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i
        self._joints = [self.joint_index[name] for name in JOINTS]
        if not show_exo:  # the markers transparent: TinyRenderer then leaves them out
            for name in self.exo.point_names:
                pybullet.changeVisualShape(self.robot, self.link_index[name], rgbaColor=[1, 1, 1, 0],
                                           physicsClientId=self.client)

    def close(self) -> None:
        if self.client is not None and pybullet.isConnected(self.client):
            pybullet.disconnect(self.client)
        self.client = None

    def __enter__(self) -> "ArmScene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_pose(self, q: np.ndarray) -> None:
        """Joint angles q [7] rad (``pipeline.arm.JOINTS`` order)."""
        for i, angle in zip(self._joints, np.asarray(q, dtype=float)):
            pybullet.resetJointState(self.robot, i, float(angle), physicsClientId=self.client)

    def link_frame(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """(position [3] m, rotation matrix [3, 3]) of a URDF link frame in T at the current pose."""
        index = self.link_index[link]
        if index < 0:
            pos, quat = pybullet.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        else:
            state = pybullet.getLinkState(self.robot, index, computeForwardKinematics=True, physicsClientId=self.client)
            pos, quat = state[4], state[5]
        rot = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(pos), rot

    def link_position(self, link: str) -> np.ndarray:
        return self.link_frame(link)[0]

    def path_points(self) -> np.ndarray:
        """[P, 3] m: the marker links' positions at the current pose (``CableExo.point_names`` order)."""
        return np.array([self.link_position(name) for name in self.exo.point_names])

    def cable_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(p1, p2) [n, 3] m: the cables' anchor and attachment markers at the current pose."""
        pts, n = self.path_points(), self.exo.n_cables
        return pts[:n], pts[n : 2 * n]

    def render(
        self,
        q: np.ndarray,
        forces: np.ndarray | None = None,
        width: int = 320,
        height: int = 240,
        camera: Camera = DEFAULT_CAMERA,
    ) -> np.ndarray:
        """RGB uint8 [height, width, 3] of the arm at pose q [7] rad with cable forces [n] N (None: idle).

        Cables are drawn ``2·max(1, height // 150) − 1`` px wide, 2 px more above F_max/2."""
        self.set_pose(q)
        view = pybullet.computeViewMatrix(camera.eye, camera.target, (0, 0, 1))
        proj = pybullet.computeProjectionMatrixFOV(camera.fov_deg, width / height, 0.1, 10.0)
        _, _, rgba, depth, _ = pybullet.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pybullet.ER_TINY_RENDERER,
            shadow=0,
            physicsClientId=self.client,
        )
        image = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()
        if not self.show_exo:
            return image
        depth = np.asarray(depth, dtype=float).reshape(height, width)
        pts = self.path_points()
        level = np.zeros(self.exo.n_cables) if forces is None else np.clip(np.asarray(forces) / self.exo.f_max, 0, 1)
        clip_from_world = np.array(proj).reshape(4, 4).T @ np.array(view).reshape(4, 4).T
        colours, base = cable_colours(level), max(1, height // 150)
        for (i, j), k in zip(self.exo.segments, self.exo.segment_cable):
            radius = base + (level[k] >= 0.5)
            _draw_line(image, depth, clip_from_world, pts[i], pts[j], colours[k], radius=radius)
        return image


def _draw_line(image, depth, clip_from_world, a, b, colour, radius: int) -> None:
    """Rasterise the 3D segment a→b (m) into image in place, (2·radius − 1) px wide, where not occluded."""
    h, w = depth.shape
    t = np.linspace(0.0, 1.0, 4 * max(h, w))[:, None]
    pts = np.hstack([a + t * (b - a), np.ones((len(t), 1))]) @ clip_from_world.T
    ndc = pts[:, :3] / pts[:, 3:4]
    col = np.round((ndc[:, 0] + 1) / 2 * (w - 1)).astype(int)
    row = np.round((1 - ndc[:, 1]) / 2 * (h - 1)).astype(int)
    z = (ndc[:, 2] + 1) / 2  # window depth, as the depth buffer stores it
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    col, row, z = col[inside], row[inside], z[inside]
    visible = z <= depth[row, col] + 1e-4
    col, row = col[visible], row[visible]
    for dr in range(-radius + 1, radius):
        for dc in range(-radius + 1, radius):
            image[np.clip(row + dr, 0, h - 1), np.clip(col + dc, 0, w - 1)] = colour


class BulletRenderer:
    """Frames for ``env.render()``: an ``ArmScene`` of the configured layout, created on first use and
    rebuilt when the attachment shifts change (a new episode moved the attachments)."""

    def __init__(self, physics: PhysicsConfig, width: int = 320, height: int = 240):
        self.physics = physics
        self.width, self.height = width, height
        self._scene: ArmScene | None = None
        self._shifts: np.ndarray | None = None

    def render(self, q: np.ndarray, forces: np.ndarray | None = None, shifts: np.ndarray | None = None) -> np.ndarray:
        """RGB uint8 [height, width, 3] at pose q [7] rad (reference + deviation) with cable forces [n] N
        and attachment shifts [n, 3] m (None: none)."""
        shifts = np.zeros((0, 3)) if shifts is None else np.array(shifts, dtype=float)  # [0, 3]: none
        if self._scene is not None and not np.array_equal(shifts, self._shifts):
            self.close()
        if self._scene is None:
            exo = CableExo(self.physics.exo, self.physics.body.hand_length)
            self._scene, self._shifts = ArmScene(exo, self.physics.body, shifts if len(shifts) else None), shifts
        return self._scene.render(q, forces, self.width, self.height)

    def close(self) -> None:
        if self._scene is not None:
            self._scene.close()
            self._scene = None
