"""The arm and exoskeleton in pybullet (DIRECT mode, no GUI): link frames and software rendering.

``ArmScene(exo)`` loads the URDF of ``pipeline.sim.urdf`` into its own pybullet client. The
simulator's dynamics do not run in pybullet (the anatomy model does, ``pipeline.sim.anatomy``);
pybullet checks the numpy kinematics (``link_frame``, ``path_points``) and draws frames:
``render(q, forces, width, height)`` returns RGB uint8 [H, W, 3] from pybullet's CPU renderer
(ER_TINY_RENDERER), every cable segment drawn as a line, its colour from grey (no force) to red
(F_max), hidden where the arm or torso is in front of it. ``BulletRenderer(physics_config)`` is the
environment's lazy wrapper: ``render(q, forces)``, ``close()``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pybullet

from pipeline.arm import JOINTS
from pipeline.sim.exo import CableExo
from pipeline.sim.kinematics import BodyConfig
from pipeline.sim.physics import PhysicsConfig
from pipeline.sim.urdf import build_urdf

#: Camera: front-right of the person, looking at the right arm (m, torso frame).
CAMERA_EYE = (1.5, -2.3, 1.45)
CAMERA_TARGET = (0.1, -0.4, 0.9)
CAMERA_FOV_DEG = 38.0
CABLE_IDLE_RGB = np.array([120.0, 120.0, 120.0])
CABLE_FULL_RGB = np.array([230.0, 20.0, 20.0])


class ArmScene:
    """One pybullet DIRECT client holding the arm (close() or use as a context manager)."""

    def __init__(self, exo: CableExo | None = None, body: BodyConfig | None = None, shifts: np.ndarray | None = None):
        self.exo = exo or CableExo()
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
        self, q: np.ndarray, forces: np.ndarray | None = None, width: int = 320, height: int = 240
    ) -> np.ndarray:
        """RGB uint8 [height, width, 3] of the arm at pose q [7] rad with cable forces [n] N (None: idle)."""
        self.set_pose(q)
        view = pybullet.computeViewMatrix(CAMERA_EYE, CAMERA_TARGET, (0, 0, 1))
        proj = pybullet.computeProjectionMatrixFOV(CAMERA_FOV_DEG, width / height, 0.1, 10.0)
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
        depth = np.asarray(depth, dtype=float).reshape(height, width)
        pts = self.path_points()
        level = np.zeros(self.exo.n_cables) if forces is None else np.clip(np.asarray(forces) / self.exo.f_max, 0, 1)
        clip_from_world = np.array(proj).reshape(4, 4).T @ np.array(view).reshape(4, 4).T
        for (i, j), k in zip(self.exo.segments, self.exo.segment_cable):
            colour = (CABLE_IDLE_RGB + level[k] * (CABLE_FULL_RGB - CABLE_IDLE_RGB)).astype(np.uint8)
            _draw_line(image, depth, clip_from_world, pts[i], pts[j], colour, radius=1 if level[k] < 0.5 else 2)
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
    """Frames for ``env.render()``: an ``ArmScene`` of the configured layout, created on first use."""

    def __init__(self, physics: PhysicsConfig | None = None, width: int = 320, height: int = 240):
        self.physics = physics or PhysicsConfig()
        self.width, self.height = width, height
        self._scene: ArmScene | None = None

    def render(self, q: np.ndarray, forces: np.ndarray | None = None) -> np.ndarray:
        """RGB uint8 [height, width, 3] at pose q [7] rad (reference + deviation) with cable forces [n] N."""
        if self._scene is None:
            exo = CableExo(self.physics.exo, self.physics.body.hand_length)
            self._scene = ArmScene(exo, self.physics.body)
        return self._scene.render(q, forces, self.width, self.height)

    def close(self) -> None:
        if self._scene is not None:
            self._scene.close()
            self._scene = None
