"""pybullet model: its link frames agree with the numpy kinematics; the chain, masses and renderer."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest
import yaml

from tests.shipped import HAND_LENGTH, PHYSICS, shipped_config
from pipeline.arm import JOINTS
from pipeline.body import BodyConfig
from pipeline.config import CONF_DIR
from pipeline.sim.bullet import ArmScene
from pipeline.sim.exo import CableExo, ExoLayoutConfig
from pipeline.sim.kinematics import BODIES, forward_kinematics
from pipeline.config import from_conf
from pipeline.sim.urdf import MASS_FRACTION

def _layout(name: str) -> ExoLayoutConfig:
    return from_conf(ExoLayoutConfig, "sim.exo", [f"sim/exo={name}"])


def _paper_plus() -> ExoLayoutConfig:
    return _layout("paper_plus")


def _exo(layout: ExoLayoutConfig | None = None) -> CableExo:
    return CableExo(layout or _layout("paper"), HAND_LENGTH)


LOW = np.radians([-40, -150, -80, -10, -87, -60, -30])
HIGH = np.radians([160, 33, 80, 150, 80, 60, 30])


@pytest.fixture(scope="module")
def scene():
    with ArmScene(_exo(), PHYSICS.body) as s:
        yield s


def test_numpy_kinematics_agrees_with_pybullet_link_frames_to_a_micrometre(scene):
    exo = scene.exo
    rng = np.random.default_rng(0)
    for q in rng.uniform(LOW, HIGH, size=(25, 7)):
        scene.set_pose(q)
        pose = forward_kinematics(q)
        for b, link in enumerate(BODIES[1:], start=1):
            pos, rot = scene.link_frame(link)
            np.testing.assert_allclose(pos, pose.origin[0, b], atol=1e-6)
            np.testing.assert_allclose(rot, pose.rotation[0, b], atol=1e-6)
        p1, p2 = scene.cable_points()
        n1, n2 = exo.cable_points(q[None])
        np.testing.assert_allclose(p1, n1[0], atol=1e-6)
        np.testing.assert_allclose(p2, n2[0], atol=1e-6)


def test_shifted_attachments_agree_too():
    exo = _exo()
    shifts = np.random.default_rng(1).uniform(-0.02, 0.02, size=(exo.n_cables, 3))
    q = np.radians([60, -40, 30, 90, 20, 0, 0])
    with ArmScene(exo, PHYSICS.body, shifts=shifts) as s:
        s.set_pose(q)
        np.testing.assert_allclose(s.cable_points()[1], exo.cable_points(q[None], shifts)[1][0], atol=1e-6)


@pytest.mark.parametrize("layout", ["paper_plus", "cuff"])
def test_guide_points_agree_too(layout):
    exo = _exo(_layout(layout))
    assert len(exo.point_names) == 2 * exo.n_cables + 2
    q = np.radians([20, -30, 10, 100, 30, 0, 0])
    with ArmScene(exo, PHYSICS.body) as s:
        s.set_pose(q)
        np.testing.assert_allclose(s.path_points(), exo.path_points(q[None])[0], atol=1e-6)


def test_chain_order_joint_types_and_segment_masses(scene):
    c = scene.client
    revolute = [
        pybullet.getJointInfo(scene.robot, i, physicsClientId=c)[1].decode()
        for i in range(pybullet.getNumJoints(scene.robot, physicsClientId=c))
        if pybullet.getJointInfo(scene.robot, i, physicsClientId=c)[2] == pybullet.JOINT_REVOLUTE
    ]
    assert tuple(revolute) == JOINTS
    parents = [pybullet.getJointInfo(scene.robot, scene.joint_index[j], physicsClientId=c)[16] for j in JOINTS]
    assert parents == [-1] + [scene.joint_index[j] for j in JOINTS[:-1]]  # each joint hangs off the previous
    for link, fraction in MASS_FRACTION.items():
        mass = pybullet.getDynamicsInfo(scene.robot, scene.link_index[link], physicsClientId=c)[0]
        assert mass == pytest.approx(fraction * shipped_config(BodyConfig).mass)


def test_render_draws_the_arm_and_colours_loaded_cables(scene):
    q = np.radians([30, -20, 0, 60, 0, 0, 0])
    idle = scene.render(q, np.zeros(7), width=160, height=120)
    assert idle.shape == (120, 160, 3) and idle.dtype == np.uint8
    assert len(np.unique(idle.reshape(-1, 3), axis=0)) > 10  # not a blank frame

    def red(img):
        return np.sum((img[..., 0] > 200) & (img[..., 1] < 60) & (img[..., 2] < 60))

    loaded = scene.render(q, scene.exo.f_max, width=160, height=120)
    assert red(idle) == 0 and red(loaded) > 20


def test_bullet_renderer_uses_the_configured_layout_and_closes():
    from pipeline.sim.bullet import BulletRenderer
    from pipeline.sim.physics import PhysicsConfig

    renderer = BulletRenderer(shipped_config(PhysicsConfig, exo=_paper_plus()), width=64, height=48)
    frame = renderer.render(np.zeros(7), np.full(7, 10.0))
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    assert renderer._scene.exo.names[5] == "shoulder_lateral"
    client = renderer._scene.client
    renderer.close()
    assert not pybullet.isConnected(client)


def test_bullet_renderer_rebuilds_its_scene_only_when_the_attachments_move():
    from pipeline.sim.bullet import BulletRenderer

    renderer = BulletRenderer(PHYSICS, width=64, height=48)
    shifts = np.zeros((7, 3))
    renderer.render(np.zeros(7), None, shifts)
    scene = renderer._scene
    renderer.render(np.full(7, 0.1), None, shifts.copy())  # same attachments: the same scene
    assert renderer._scene is scene
    shifts[0, 2] = 0.01  # a new episode moved an attachment: the scene is rebuilt and the old one closed
    frame = renderer.render(np.zeros(7), np.full(7, 10.0), shifts)
    assert renderer._scene is not scene and scene.client is None
    assert frame.shape == (48, 64, 3)
    renderer.close()
