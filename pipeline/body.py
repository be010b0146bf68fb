"""The modelled arm's body, shared by the simulator and the tremor identification.

The nominal anatomy of ``I·q̈ + D·q̇ + K·q = τ`` (Davidson & Charles 2017; docs/model.md §1): I in
kg·m², D in N·m·s/rad, K in N·m/rad, [7, 7] in the joint order ``pipeline.arm.JOINTS``
(``AnatomyConfig``, ``sim.anatomy``), and the modelled person (``BodyConfig``, ``sim.body``): body
mass (kg; the segment masses are fractions of it, ``pipeline.sim.urdf``) and hand length (m). The
simulator discretises and randomises the anatomy (``pipeline.sim.anatomy``); the tremor
identification scales its inertia to a subject's body (``pipeline.tremor.body``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# fmt: off
I_NOMINAL = np.array([
    [ 0.269, 0.0,    0.0,    0.076, 0.0,    0.0,   -0.014],
    [ 0.0,   0.196,  0.083,  0.0,  -0.002,  0.009,  0.0  ],
    [ 0.0,   0.083,  0.079,  0.0,   0.0,    0.011,  0.0  ],
    [ 0.076, 0.0,    0.0,    0.076, 0.0,    0.0,   -0.012],
    [ 0.0,  -0.002,  0.0,    0.0,   0.002,  0.0,    0.0  ],
    [ 0.0,   0.009,  0.011,  0.0,   0.0,    0.003,  0.0  ],
    [-0.014, 0.0,    0.0,   -0.012, 0.0,    0.0,    0.003]])
D_NOMINAL = np.array([
    [0.756, 0.184, 0.020, 0.187, 0.0,   0.0,    0.0  ],
    [0.184, 0.383, 0.267, 0.0,   0.0,   0.0,    0.0  ],
    [0.020, 0.267, 0.524, 0.0,   0.0,   0.0,    0.0  ],
    [0.187, 0.0,   0.0,   0.607, 0.0,   0.0,    0.0  ],
    [0.0,   0.0,   0.0,   0.0,   0.021, 0.001,  0.008],
    [0.0,   0.0,   0.0,   0.0,   0.001, 0.028, -0.003],
    [0.0,   0.0,   0.0,   0.0,   0.008, -0.003, 0.082]])
K_NOMINAL = np.array([
    [10.80, 2.626, 0.279, 2.670, 0.0,   0.0,    0.0  ],
    [2.626, 5.468, 3.821, 0.0,   0.0,   0.0,    0.0  ],
    [0.279, 3.821, 7.486, 0.0,   0.0,   0.0,    0.0  ],
    [2.670, 0.0,   0.0,   8.670, 0.0,   0.0,    0.0  ],
    [0.0,   0.0,   0.0,   0.0,   0.756, 0.018,  0.291],
    [0.0,   0.0,   0.0,   0.0,   0.018, 0.992, -0.099],
    [0.0,   0.0,   0.0,   0.0,   0.291, -0.099, 2.920]])
# fmt: on


@dataclass
class AnatomyConfig:
    """Nominal anatomy matrices (7×7 nested lists): inertia kg·m², damping N·m·s/rad, stiffness N·m/rad."""

    inertia: list[list[float]] = field(default_factory=lambda: I_NOMINAL.tolist())
    damping: list[list[float]] = field(default_factory=lambda: D_NOMINAL.tolist())
    stiffness: list[list[float]] = field(default_factory=lambda: K_NOMINAL.tolist())

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(I, D, K) as [7, 7] float arrays; raises ValueError unless each is symmetric 7×7."""
        out = []
        for name, m in (("inertia", self.inertia), ("damping", self.damping), ("stiffness", self.stiffness)):
            a = np.asarray(m, dtype=float)
            if a.shape != (7, 7) or not np.allclose(a, a.T):
                raise ValueError(f"anatomy.{name} must be a symmetric 7x7 matrix, got shape {a.shape}")
            out.append(a)
        return out[0], out[1], out[2]


#: Hand length wrist → fingertip, m (not in docs/model.md §2; ≈ 0.108 × 1.76 m stature, Winter 2009).
HAND_LENGTH = 0.19


@dataclass
class BodyConfig:
    """The modelled person: body mass (kg; segment masses are fractions of it) and hand length (m)."""

    mass: float = 81.5
    hand_length: float = HAND_LENGTH
