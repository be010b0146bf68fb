"""TD7 policy checkpoints: assess the current policy by its minimum return over a few episodes.

Training is paused while a policy is assessed. After every finished episode the assessor says
whether to keep assessing, to train (the policy did worse than the best checkpoint: assessment
ends early), or to checkpoint then train (it lasted ``max_eps`` episodes with a minimum return
at least the best so far). Before ``steps_before_checkpointing`` gradient updates an assessment is
``max_eps_early`` episodes (1); from then on ``max_eps_late`` (20), and the best minimum return is
multiplied once by ``reset_weight`` (0.9, as in TD7; with negative returns this raises the bar).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


@dataclass
class Decision:
    checkpoint: bool  # copy the current policy into the checkpoint now
    train: bool  # end the assessment: run the pending gradient updates


@dataclass
class CheckpointAssessor:
    reset_weight: float = 0.9
    steps_before_checkpointing: int = 750_000
    max_eps_early: int = 1
    max_eps_late: int = 20
    # running state
    max_eps: int = 0
    eps_since_update: int = 0
    min_return: float = math.inf
    best_min_return: float = -math.inf
    late: bool = False
    checkpoints: int = 0

    def __post_init__(self) -> None:
        if self.max_eps == 0:
            self.max_eps = self.max_eps_early

    def episode_end(self, episode_return: float) -> Decision:
        """Account one finished episode of the policy under assessment."""
        self.eps_since_update += 1
        self.min_return = min(self.min_return, float(episode_return))
        if self.min_return < self.best_min_return:
            decision = Decision(checkpoint=False, train=True)
        elif self.eps_since_update >= self.max_eps:
            self.best_min_return = self.min_return
            self.checkpoints += 1
            decision = Decision(checkpoint=True, train=True)
        else:
            return Decision(checkpoint=False, train=False)
        self.eps_since_update, self.min_return = 0, math.inf
        return decision

    def before_update(self, training_steps: int) -> None:
        """Call before each gradient update with the updates done so far (switches to late phase)."""
        if not self.late and training_steps >= self.steps_before_checkpointing:
            self.late = True
            self.best_min_return *= self.reset_weight
            self.max_eps = self.max_eps_late

    def state_dict(self) -> dict[str, Any]:
        return asdict(self)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            setattr(self, k, v)
