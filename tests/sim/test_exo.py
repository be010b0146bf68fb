"""Cable geometry and joint torques: virtual work, pull direction, levers about joint centres, layouts."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from pipeline.arm import ELBOW_CENTRE_ZERO, JOINTS, SHOULDER_CENTRE, WRIST_CENTRE_ZERO, segment_rotations
from pipeline.config import from_conf
from pipeline.sim.exo import CableConfig, CableExo, ExoLayoutConfig, torques
from pipeline.sim.kinematics import forward_kinematics, joint_positions
from tests.shipped import HAND_LENGTH

SAA, EFE = JOINTS.index("SAA"), JOINTS.index("EFE")
LOW = np.radians([-30, -60, -60, 0, -60, -30, -20])
HIGH = np.radians([120, 20, 60, 130, 60, 30, 20])


def _poses(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(LOW, HIGH, size=(n, 7))


def _hand_layout() -> ExoLayoutConfig:
    """The paper's layout plus a forearm → hand cable, to exercise every joint."""
    cables = _layout("paper").cables + [
        CableConfig("wrist", "forearm", [0.06, -0.475, 0.5], "hand", [0.04, -0.47, 0.36], 10.0, [])
    ]
    return ExoLayoutConfig("paper_hand", cables)


@functools.cache
def _layout(name: str) -> ExoLayoutConfig:
    """The layout of conf/sim/exo/<name>.yaml (the Hydra option sim/exo=<name>)."""
    return from_conf(ExoLayoutConfig, "sim.exo", [f"sim/exo={name}"])


def _exo(layout: ExoLayoutConfig | None = None) -> CableExo:
    return CableExo(layout or _layout("paper"), HAND_LENGTH)


def _paper_plus() -> ExoLayoutConfig:
    return _layout("paper_plus")


def _lengths(exo: CableExo, q: np.ndarray, shifts=None) -> np.ndarray:
    pts = exo.path_points(q, shifts)
    seg = np.linalg.norm(pts[:, exo.segments[:, 0]] - pts[:, exo.segments[:, 1]], axis=-1)
    return np.stack([seg[:, exo.segment_cable == k].sum(axis=1) for k in range(exo.n_cables)], axis=1)


@pytest.mark.parametrize(
    "layout", [_layout("paper"), _hand_layout(), _paper_plus(), _layout("cuff")],
    ids=["paper", "with_hand_cable", "paper_plus_guides", "forearm_cuff"],
)
def test_torque_matrix_is_the_virtual_work_of_the_cable_tension(layout):
    """τ_j = −F·∂L/∂q_j: an independent check of axes, centres, force direction (pull), distal sums, guides."""
    exo = _exo(layout)
    q = _poses(16)
    shifts = np.random.default_rng(1).uniform(-0.02, 0.02, size=(16, exo.n_cables, 3))
    m = exo.torque_matrix(q, shifts)
    h = 1e-6
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        dl = (_lengths(exo, q + dq, shifts) - _lengths(exo, q - dq, shifts)) / (2 * h)
        np.testing.assert_allclose(m[:, j], -dl, atol=1e-8)


def test_cables_on_the_forearm_cuff_exert_no_pronation_torque_but_still_flex_and_extend():
    """The cuff follows EFE, not FPS: whatever the pose and attachment shifts, its cables leave FPS alone."""
    fps = JOINTS.index("FPS")
    q = _poses(40)
    shifts = np.random.default_rng(3).uniform(0.0, 0.025, size=(40, 7, 3))
    cuff, plain = _exo(_layout("cuff")), _exo(_paper_plus())
    elbow = [cuff.names.index("elbow_front"), cuff.names.index("elbow_back")]
    assert np.abs(cuff.torque_matrix(q, shifts)[:, fps][:, elbow]).max() < 1e-12
    assert np.abs(plain.torque_matrix(q, shifts)[:, fps][:, elbow]).max() > 1e-3  # on the forearm they twist it
    m = cuff.torque_matrix(q)
    assert (m[:, EFE, elbow[0]] > 1e-3).all() and (m[:, EFE, elbow[1]] < -1e-3).all()  # flexes / extends
    # the cuff's points do not move with FPS, and move with EFE
    dq = np.zeros(7)
    dq[fps] = 0.3
    np.testing.assert_allclose(cuff.cable_points(q + dq, shifts)[1][:, elbow], cuff.cable_points(q, shifts)[1][:, elbow], atol=1e-12)


def test_elbow_cables_give_no_shoulder_torque_at_any_pose():
    exo = _exo()
    m = exo.torque_matrix(_poses(50))
    elbow = [exo.names.index("elbow_front"), exo.names.index("elbow_back")]
    assert np.abs(m[:, :3][:, :, elbow]).max() < 1e-12
    assert np.abs(m[:, EFE][:, elbow]).min() > 1e-3


def test_elbow_lever_is_about_the_elbow_joint_centre():
    """At rest the front elbow cable's attachment is 0.234 m from the elbow centre (not a CoM 0.72 m away)."""
    exo = _exo()
    k = exo.names.index("elbow_front")
    p1, p2 = exo.cable_points(np.zeros((1, 7)))
    r = p2[0, k] - ELBOW_CENTRE_ZERO
    assert np.linalg.norm(r) == pytest.approx(0.234, abs=1e-3)
    u = (p1[0, k] - p2[0, k]) / np.linalg.norm(p1[0, k] - p2[0, k])
    moment_arm = -(r[2] * u[0] - r[0] * u[2])  # about -y: (r × u)·(-y)
    m = exo.torque_matrix(np.zeros((1, 7)))
    assert m[0, EFE, k] == pytest.approx(moment_arm, abs=1e-12)
    assert 0.07 < m[0, EFE, k] < 0.08  # flexion, N·m per N
    assert m[0, EFE, exo.names.index("elbow_back")] < 0  # extension


def test_paper_layout_drives_saa_essentially_one_way_at_rest():
    """With pull-only straight cables the four torso cables adduct (+SAA, pipeline.arm signs) and the
    top cable abducts only weakly: the one-sided SAA of docs/model.md §3 (the authors' 'negative' is the opposite sign
    convention, abduction +)."""
    exo = _exo()
    saa = exo.torque_matrix(np.zeros((1, 7)))[0, SAA] * exo.f_max  # N·m at F_max
    torso = [k for k, c in enumerate(exo.layout.cables) if c.anchor_body == "torso" and c.name != "shoulder_top"]
    assert len(torso) == 4 and np.all(saa[torso] > 6.0)
    assert -1.0 < saa[exo.names.index("shoulder_top")] < 0
    assert -saa[saa < 0].sum() < 0.1 * saa[saa > 0].sum()


def test_cable_lengths_are_path_lengths():
    exo = _exo(_paper_plus())
    q = _poses(5)
    np.testing.assert_allclose(exo.cable_lengths(q), _lengths(exo, q), atol=1e-15)
    p1, p2 = exo.cable_points(q)
    straight = np.linalg.norm(p1 - p2, axis=-1)
    k = exo.names.index("elbow_back")
    assert np.all(exo.cable_lengths(q)[:, k] >= straight[:, k])
    others = [i for i in range(7) if i != k]
    np.testing.assert_allclose(exo.cable_lengths(q)[:, others], straight[:, others], atol=1e-15)


def test_guided_back_elbow_cable_extends_at_every_flexion_while_the_straight_one_reverses():
    q = np.zeros((17, 7))
    q[:, EFE] = np.radians(np.linspace(-10, 150, 17))
    straight = _exo().torque_matrix(q)[:, EFE, 1]
    guided = _exo(_paper_plus()).torque_matrix(q)[:, EFE, 1]
    assert np.all(guided < 0)
    assert straight[0] < 0 < straight[-1]
    crossing = np.degrees(np.interp(0.0, straight, q[:, EFE]))
    assert 30 < crossing < 40


def test_paper_plus_layout_can_push_saa_both_ways():
    exo = _exo(_paper_plus())
    saa = exo.torque_matrix(np.zeros((1, 7)))[0, SAA] * exo.f_max
    assert exo.n_cables == 7
    assert saa.min() < -5.0 and saa.max() > 5.0


def test_torques_are_linear_in_force_and_scaled_by_precision():
    exo = _exo()
    m = exo.torque_matrix(_poses(4))
    f = np.random.default_rng(2).uniform(0, 1, (4, 7)) * exo.f_max
    prec = np.full(7, 1.03)
    np.testing.assert_allclose(torques(m, 2 * f), 2 * torques(m, f))
    np.testing.assert_allclose(torques(m, f, prec), 1.03 * torques(m, f))
    np.testing.assert_allclose(torques(m, f)[0], m[0] @ f[0])


def test_forward_kinematics_matches_pipeline_arm_rotations_and_joint_centres():
    q = _poses(30)
    pose = forward_kinematics(q)
    r_tu, r_tf = segment_rotations(q)
    np.testing.assert_allclose(pose.rotation[:, 1], r_tu.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(pose.rotation[:, 2], r_tf.as_matrix(), atol=1e-12)
    centres = joint_positions(np.zeros(7), HAND_LENGTH)[0]
    np.testing.assert_allclose(centres[:3], [SHOULDER_CENTRE, ELBOW_CENTRE_ZERO, WRIST_CENTRE_ZERO], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pose.axis, axis=-1), 1.0)


def test_joint_signs_move_the_arm_as_anatomy_says():
    def wrist(**angles):
        q = np.zeros(7)
        for name, deg in angles.items():
            q[JOINTS.index(name)] = np.radians(deg)
        return joint_positions(q, HAND_LENGTH)[0, 2] - WRIST_CENTRE_ZERO

    assert wrist(SFE=30)[0] > 0.1  # flexion lifts the arm forwards
    assert wrist(SAA=-30)[1] < -0.1  # abduction lifts it sideways, away from the body
    assert wrist(EFE=90)[0] > 0.3  # elbow flexion brings the forearm forwards
    assert wrist(EFE=90, SEIR=30)[1] < -0.1  # external rotation swings the flexed forearm outwards


def test_shifts_move_attachments_with_their_body():
    exo = _exo()
    q = _poses(3)
    shifts = np.zeros((exo.n_cables, 3))
    shifts[0] = [0.01, -0.02, 0.005]
    p1a, p2a = exo.cable_points(q)
    p1b, p2b = exo.cable_points(q, shifts)
    np.testing.assert_array_equal(p1a, p1b)
    np.testing.assert_allclose(p2b[:, 1:], p2a[:, 1:], atol=1e-15)
    np.testing.assert_allclose(p2b[:, 0] - p2a[:, 0], forward_kinematics(q).rotation[:, 2] @ shifts[0], atol=1e-15)


def test_bad_layouts_are_rejected():
    with pytest.raises(ValueError, match="elbow"):
        _exo(ExoLayoutConfig("bad", [CableConfig("x", "torso", [0, 0, 1], "elbow", [0, 0, 0.5], 40.0, [])]))
    with pytest.raises(ValueError, match="same body"):
        _exo(ExoLayoutConfig("bad", [CableConfig("x", "torso", [0, 0, 1], "torso", [0, 0, 0.5], 40.0, [])]))


def test_evaluate_returns_what_the_separate_calls_return():
    exo = _exo()
    q = _poses(8)
    shifts = np.random.default_rng(4).uniform(-0.02, 0.02, size=(8, exo.n_cables, 3))
    geo = exo.evaluate(q, shifts)
    p1, p2 = exo.cable_points(q, shifts)
    np.testing.assert_allclose(geo.matrix, exo.torque_matrix(q, shifts), atol=1e-15)
    np.testing.assert_allclose(geo.anchors, p1, atol=1e-15)
    np.testing.assert_allclose(geo.attachments, p2, atol=1e-15)
    np.testing.assert_allclose(geo.joints, exo.joint_positions(q), atol=1e-15)
    assert geo.matrix.shape == (8, 7, 7) and geo.joints.shape == (8, 4, 3)


def _reference_geometry(exo: CableExo, q: np.ndarray, shifts: np.ndarray):
    """Torque matrix and path points by the plain formulas: scipy rotations, a loop over segments, np.cross."""
    from scipy.spatial.transform import Rotation

    from pipeline.arm import FOREARM_LENGTH, UPPER_ARM_LENGTH
    from pipeline.sim.kinematics import JOINT_BODY

    r_tu, r_tf = segment_rotations(q)
    r_th = r_tf * Rotation.from_euler("XY", np.stack([q[:, 5], -q[:, 6]], axis=1))
    r_tc = r_tu * Rotation.from_euler("Y", -q[:, 3:4])  # the forearm cuff: after EFE, before FPS
    rot = [np.broadcast_to(np.eye(3), (len(q), 3, 3)), r_tu.as_matrix(), r_tf.as_matrix(), r_th.as_matrix(), r_tc.as_matrix()]
    origin = [np.zeros((len(q), 3)), np.broadcast_to(SHOULDER_CENTRE, (len(q), 3))]
    origin.append(origin[1] - UPPER_ARM_LENGTH * rot[1][:, :, 2])
    origin.append(origin[2] - FOREARM_LENGTH * rot[2][:, :, 2])
    origin.append(origin[2])
    moved_by = [set(), {0, 1, 2}, {0, 1, 2, 3, 4}, set(range(7)), {0, 1, 2, 3}]  # joints that move each body
    sfe_x = np.stack([np.cos(q[:, 0]), np.zeros(len(q)), np.sin(q[:, 0])], axis=1)  # Ry(−SFE)·x
    axes = [np.broadcast_to([0.0, -1.0, 0.0], (len(q), 3)), sfe_x, -rot[1][:, :, 2], -rot[1][:, :, 1],
            rot[2][:, :, 2], rot[2][:, :, 0], -rot[3][:, :, 1]]
    local = np.broadcast_to(exo.point_local, (len(q),) + exo.point_local.shape).copy()
    local[:, exo.n_cables : 2 * exo.n_cables] += shifts
    pts = np.stack([(rot[b] @ local[:, i, :, None])[..., 0] + origin[b] for i, b in enumerate(exo.point_body)], axis=1)
    m = np.zeros((len(q), 7, exo.n_cables))
    for (i, k), cable in zip(exo.segments, exo.segment_cable):
        u = (pts[:, i] - pts[:, k]) / np.linalg.norm(pts[:, i] - pts[:, k], axis=1, keepdims=True)
        for j in range(7):
            sign = float(j in moved_by[exo.point_body[k]]) - float(j in moved_by[exo.point_body[i]])
            lever = np.cross(pts[:, k] - origin[JOINT_BODY[j]], u)
            m[:, j, cable] += sign * np.sum(axes[j] * lever, axis=1)
    return m, pts


@pytest.mark.parametrize(
    "layout", [_layout("paper"), _hand_layout(), _paper_plus(), _layout("cuff")],
    ids=["paper", "with_hand_cable", "paper_plus_guides", "forearm_cuff"],
)
@pytest.mark.parametrize("n", [1, 2, 9, 40])  # np.matmul below 9 poses, broadcasting above
def test_fast_geometry_equals_the_plain_formulas(layout, n):
    exo = _exo(layout)
    rng = np.random.default_rng(n)
    q = rng.uniform(-np.pi, np.pi, size=(n, 7))
    shifts = rng.uniform(-0.025, 0.025, size=(n, exo.n_cables, 3))
    m_ref, pts_ref = _reference_geometry(exo, q, shifts)
    for _ in range(2):  # the second call reuses the scratch buffers
        geo = exo.evaluate(q, shifts)
        np.testing.assert_allclose(geo.matrix, m_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(exo.path_points(q, shifts), pts_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(geo.attachments, pts_ref[:, exo.n_cables : 2 * exo.n_cables], rtol=0, atol=1e-12)
    shared = shifts[0]
    np.testing.assert_allclose(exo.torque_matrix(q, shared), _reference_geometry(exo, q, np.broadcast_to(shared, shifts.shape))[0], rtol=0, atol=1e-12)
    assert geo.matrix.flags.c_contiguous


def test_returned_geometry_is_not_overwritten_by_the_next_call():
    exo = _exo()
    q = _poses(2)
    geo = exo.evaluate(q)
    kept = [geo.matrix.copy(), geo.anchors.copy(), geo.attachments.copy(), geo.joints.copy()]
    exo.evaluate(_poses(2, seed=5))
    for a, b in zip(kept, [geo.matrix, geo.anchors, geo.attachments, geo.joints]):
        np.testing.assert_array_equal(a, b)
