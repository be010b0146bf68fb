"""The modelled arm's body, shared by the simulator and the tremor identification.

The nominal anatomy of ``I·q̈ + D·q̇ + K·q = τ`` (Davidson & Charles 2017; docs/model.md §1): I in
kg·m², D in N·m·s/rad, K in N·m/rad, [7, 7] in the joint order ``pipeline.arm.JOINTS``
(``AnatomyConfig``, ``sim.anatomy``: its values are in conf/sim/default.yaml), and the modelled
person (``BodyConfig``, ``sim.body``): body mass (kg; the segment masses are fractions of it,
``pipeline.sim.urdf``) and hand length (m; ≈ 0.108 × 1.76 m stature, Winter 2009). The
simulator discretises and randomises the anatomy (``pipeline.sim.anatomy``); the tremor
identification scales its inertia to a subject's body (``pipeline.tremor.body``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np



@dataclass
class AnatomyConfig:
    """Nominal anatomy matrices (7×7 nested lists): inertia kg·m², damping N·m·s/rad, stiffness N·m/rad."""

    inertia: list[list[float]]
    damping: list[list[float]]
    stiffness: list[list[float]]

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(I, D, K) as [7, 7] float arrays; raises ValueError unless each is symmetric 7×7."""
        out = []
        for name, m in (("inertia", self.inertia), ("damping", self.damping), ("stiffness", self.stiffness)):
            a = np.asarray(m, dtype=float)
            if a.shape != (7, 7) or not np.allclose(a, a.T):
                raise ValueError(f"anatomy.{name} must be a symmetric 7x7 matrix, got shape {a.shape}")
            out.append(a)
        return out[0], out[1], out[2]


@dataclass
class BodyConfig:
    """The modelled person: body mass (kg; segment masses are fractions of it) and hand length (m)."""

    mass: float
    hand_length: float
