"""Typed configuration of the TD7 agent (``agent:`` in params.yaml, ``conf/agent/td7.yaml``).

The values are in ``conf/agent/``: ``td7.yaml`` is the original TD7 (Fujimoto et al. 2023, "For
SALE"), ``td7_budget.yaml`` the method's agent (the default), and each of Endrei et al.'s changes
is a switch, set together by ``td7_paper.yaml`` (``agent=td7_paper``):

==========================  ==========  ======================================
field                       original    paper
==========================  ==========  ======================================
per_group_replay            false       true (one LAP sub-buffer per movement)
group_capacity              -           250_000 transitions per movement
batch_per_group             -           128 (× 8 movements = 1024 per update)
noise_decay                 false       true (exploration + target noise → 0)
noise_type                  gaussian    pink (β = 1, one sequence per episode)
zs_dim / encoder_hidden     256         300
critic_hidden               256         320
actor_hidden                256         300
weight_decay                0           1e-7 (Adam)
updates_per_transition      1           0.125 (one update per 8-env vector step)
==========================  ==========  ======================================

Actions are in [-1, 1] (the loop rescales them to the environment's Box bounds).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pipeline.config import typed
from pipeline.errors import ConfigError


@dataclasses.dataclass
class TD7Config:
    # --- network sizes (original: 256 everywhere) ---
    zs_dim: int  # state embedding zs (and state-action embedding zsa) width
    encoder_hidden: int
    critic_hidden: int
    actor_hidden: int

    # --- optimisation ---
    lr: float  # Adam, for encoder, critic and actor
    weight_decay: float  # Adam L2 weight decay (paper: 1e-7)
    discount: float
    target_update_interval: int  # hard copy of targets and fixed encoders every N updates
    policy_update_interval: int  # actor update every N critic updates
    updates_per_transition: float  # gradient updates per environment transition collected

    # --- LAP prioritised replay ---
    lap_alpha: float
    lap_min_priority: float  # also the Huber threshold of the LAP loss
    buffer_size: int  # capacity when per_group_replay is false
    batch_size: int  # batch when per_group_replay is false
    per_group_replay: bool  # one sub-buffer per movement group (paper)
    group_capacity: int  # capacity of each sub-buffer
    batch_per_group: int  # samples drawn from each sub-buffer per update

    # --- exploration and target policy smoothing (action units, actions in [-1, 1]) ---
    exploration_noise: float  # std of the exploration noise
    noise_type: str  # gaussian | pink
    pink_beta: float  # spectral exponent of the coloured noise (1 = pink)
    target_policy_noise: float
    target_noise_clip: float
    noise_decay: bool  # decay both noises linearly to 0 over the training budget
    start_steps: int  # uniform random actions (transitions) before training starts

    # --- behaviour cloning of a teacher (TD3+BC's term, Fujimoto & Gu 2021; annealed) ---
    bc_weight: float  # λ: the actor loss adds λ·mean (π(s) − a_teacher(s))²; 0: no teacher's actions stored
    bc_anneal_steps: int  # transitions per member over which λ falls linearly to bc_floor·λ (0: constant)
    bc_floor: float  # the share of λ left after the anneal
    demo_noise: float  # std of the noise on a teacher's actions while it acts (the start_steps warm-up)

    # --- policy checkpoints (TD7 §5) ---
    use_checkpoints: bool
    checkpoint_reset_weight: float  # best min return × this when the assessment grows
    steps_before_checkpointing: int  # gradient updates with 1-episode assessments
    max_eps_early: int  # episodes per assessment before that
    max_eps_late: int  # episodes per assessment after that

    def __post_init__(self) -> None:
        problems = []
        if self.noise_type not in ("gaussian", "pink"):
            problems.append(f"noise_type must be 'gaussian' or 'pink', got {self.noise_type!r}")
        for name in ("zs_dim", "encoder_hidden", "critic_hidden", "actor_hidden", "batch_size",
                     "batch_per_group", "buffer_size", "group_capacity", "target_update_interval",
                     "policy_update_interval", "max_eps_early", "max_eps_late"):
            if getattr(self, name) < 1:
                problems.append(f"{name} must be ≥ 1, got {getattr(self, name)}")
        for name in ("lr", "lap_min_priority"):
            if getattr(self, name) <= 0:
                problems.append(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("weight_decay", "exploration_noise", "target_policy_noise", "target_noise_clip",
                     "updates_per_transition", "start_steps", "lap_alpha", "bc_weight", "bc_anneal_steps",
                     "demo_noise"):
            if getattr(self, name) < 0:
                problems.append(f"{name} must be ≥ 0, got {getattr(self, name)}")
        if not 0.0 <= self.bc_floor <= 1.0:
            problems.append(f"bc_floor must be in [0, 1], got {self.bc_floor}")
        if not 0.0 <= self.discount < 1.0:
            problems.append(f"discount must be in [0, 1), got {self.discount}")
        if problems:
            raise ConfigError("agent config", "; ".join(problems))

    @classmethod
    def from_dict(cls, values: dict[str, Any] | None, source: str = "params.yaml") -> "TD7Config":
        """Typed config from the ``agent:`` section; unknown keys raise ConfigError."""
        return typed(cls, values, source, "agent")
