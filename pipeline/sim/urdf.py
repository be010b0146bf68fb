"""URDF of torso, right arm and exoskeleton cable end points, generated from the configuration.

Links (frames as ``pipeline.sim.kinematics``: every body frame equals the torso frame T at the zero
pose, origin at its proximal joint centre, m): ``torso`` (fixed base, box 0.2 × 0.7 × 1.2 m),
``upper_arm``, ``forearm``, ``hand``, joined by the revolute chain SFE → SAA → SEIR → EFE → FPS →
WFE → WRUD through massless links ``after_SFE`` etc.; the one between EFE and FPS is the forearm
cuff ``forearm_cuff`` (``pipeline.sim.kinematics``). Joint axes and signs are ``pipeline.arm``'s
(SFE −y, SAA +x, SEIR −z, EFE −y, FPS +z, WFE +x, WRUD −y, each in its parent's frame). Segment
masses and centres of mass: Plagenhoef 1983 fractions of ``BodyConfig.mass`` (docs/model.md §2).
Each cable k has fixed marker links ``cable{k}_anchor``, ``cable{k}_attachment`` and
``cable{k}_via{i}`` (``CableExo.point_names``) whose frames lie exactly at its points (a sphere
marks each: anchors blue, attachments orange, guides green).
"""

from __future__ import annotations

import numpy as np

from pipeline.arm import FOREARM_LENGTH, JOINT_RANGE_DEG, SHOULDER_CENTRE, UPPER_ARM_LENGTH
from pipeline.body import BodyConfig
from pipeline.sim.exo import CableExo
from pipeline.sim.kinematics import BODIES, COM_FRACTION, JOINT_AXIS_LOCAL

#: Segment mass, fraction of body mass (Plagenhoef 1983, male; docs/model.md §2).
MASS_FRACTION = {"upper_arm": 0.0325, "forearm": 0.0187, "hand": 0.0065}
TORSO_SIZE = (0.2, 0.7, 1.2)  # m, x y z
TORSO_CENTRE = (0.0, 0.0, 0.8)  # m: top at 1.4 m, above the shoulder centre (1.30 m)
#: Joint name, parent link, child link, origin in the parent's frame (m).
CHAIN = (
    ("SFE", "torso", "after_SFE", tuple(SHOULDER_CENTRE)),
    ("SAA", "after_SFE", "after_SAA", (0.0, 0.0, 0.0)),
    ("SEIR", "after_SAA", "upper_arm", (0.0, 0.0, 0.0)),
    ("EFE", "upper_arm", "forearm_cuff", (0.0, 0.0, -UPPER_ARM_LENGTH)),
    ("FPS", "forearm_cuff", "forearm", (0.0, 0.0, 0.0)),
    ("WFE", "forearm", "after_WFE", (0.0, 0.0, -FOREARM_LENGTH)),
    ("WRUD", "after_WFE", "hand", (0.0, 0.0, 0.0)),
)
WRIST_RANGE_DEG = (-90.0, 90.0)  # no source gives them (docs/model.md §2); URDF limits only (the simulator never enforces them)
SKIN = (0.93, 0.76, 0.64, 1.0)
TORSO_RGBA = (0.55, 0.62, 0.72, 1.0)
ANCHOR_RGBA = (0.15, 0.35, 0.9, 1.0)
ATTACHMENT_RGBA = (0.95, 0.6, 0.1, 1.0)
VIA_RGBA = (0.2, 0.7, 0.3, 1.0)


def _v(x) -> str:
    return " ".join(f"{float(a):.9g}" for a in x)


def _inertial(mass: float, com: tuple[float, float, float], ixx: float, iyy: float, izz: float) -> str:
    return (
        f'<inertial><origin xyz="{_v(com)}"/><mass value="{mass:.9g}"/>'
        f'<inertia ixx="{ixx:.9g}" iyy="{iyy:.9g}" izz="{izz:.9g}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _visual(geometry: str, xyz, rgba) -> str:
    material = "rgba_" + "_".join(f"{round(255 * c)}" for c in rgba)  # one named material per colour
    return (
        f'<visual><origin xyz="{_v(xyz)}"/><geometry>{geometry}</geometry>'
        f'<material name="{material}"><color rgba="{_v(rgba)}"/></material></visual>'
    )


def _segment(name: str, length: float, radius: float, body: BodyConfig) -> str:
    """Link with a capsule-like cylinder visual hanging down from its origin and Plagenhoef inertia."""
    m = MASS_FRACTION[name] * body.mass
    com = COM_FRACTION[name] * length
    i_t = m * (3 * radius**2 + length**2) / 12
    vis = _visual(f'<cylinder radius="{radius}" length="{length}"/>', (0, 0, -length / 2), SKIN)
    return f'<link name="{name}">{_inertial(m, (0, 0, -com), i_t, i_t, m * radius**2 / 2)}{vis}</link>'


def _massless(name: str, visual: str = "") -> str:
    return f'<link name="{name}">{_inertial(1e-4, (0, 0, 0), 1e-8, 1e-8, 1e-8)}{visual}</link>'


def build_urdf(exo: CableExo, body: BodyConfig, shifts: np.ndarray | None = None) -> str:
    """URDF text of the arm with the cable markers of ``exo`` (attachments moved by ``shifts`` [n, 3] m)."""
    hand_len = body.hand_length
    box = '<box size="{}"/>'.format
    torso = _visual(box(_v(TORSO_SIZE)), TORSO_CENTRE, TORSO_RGBA)
    m_hand = MASS_FRACTION["hand"] * body.mass
    wx, wy = 0.08, 0.03  # m, hand box width (thumb direction) and thickness (palm normal)
    hand_inertial = _inertial(
        m_hand,
        (0, 0, -COM_FRACTION["hand"] * hand_len),
        m_hand * (wy**2 + hand_len**2) / 12,
        m_hand * (wx**2 + hand_len**2) / 12,
        m_hand * (wx**2 + wy**2) / 12,
    )
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="arm_exo">',
        f'<link name="torso">{_inertial(40.0, TORSO_CENTRE, 1.0, 1.0, 1.0)}{torso}</link>',
        _segment("upper_arm", UPPER_ARM_LENGTH, 0.045, body),
        _segment("forearm", FOREARM_LENGTH, 0.035, body),
        f'<link name="hand">{hand_inertial}{_visual(box(_v((wx, wy, hand_len))), (0, 0, -hand_len / 2), SKIN)}</link>',
    ]
    for axis, (name, parent, child, origin) in zip(JOINT_AXIS_LOCAL, CHAIN):
        lo, hi = np.radians(JOINT_RANGE_DEG.get(name, WRIST_RANGE_DEG))
        if child not in ("upper_arm", "forearm", "hand"):  # massless: the links between, and the cuff
            parts.append(_massless(child))
        parts.append(
            f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_v(origin)}"/><axis xyz="{_v(axis)}"/>'
            f'<limit lower="{lo:.9g}" upper="{hi:.9g}" effort="100" velocity="10"/></joint>'
        )
    local = exo.point_local.copy()
    if shifts is not None:
        local[exo.n_cables : 2 * exo.n_cables] += np.asarray(shifts, dtype=float)
    for name, b, xyz in zip(exo.point_names, exo.point_body, local):
        end = name.rsplit("_", 1)[1]
        rgba = ANCHOR_RGBA if end == "anchor" else ATTACHMENT_RGBA if end == "attachment" else VIA_RGBA
        parts.append(_massless(name, _visual('<sphere radius="0.012"/>', (0, 0, 0), rgba)))
        parts.append(
            f'<joint name="{name}_fix" type="fixed"><parent link="{BODIES[b]}"/><child link="{name}"/>'
            f'<origin xyz="{_v(xyz)}"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)
