"""Learning: TD7 (SALE encoder, LAP replay, policy checkpoints) with Endrei et al.'s changes.

The agent holds K independent members, one per training seed, computed as one (K = 1 is one
agent)::

    from pipeline.agent import TD7Config, TD7, Trainer
    cfg = TD7Config.from_dict(params["agent"])           # or load_typed(TD7Config, "agent")
    agent = TD7(obs_dim, action_dim, cfg, seeds=[0, 1, 2], n_groups=8, device="cpu", total_env_steps=budget)
    trainer = Trainer([make_env() for _ in seeds], agent, seeds=[0, 1, 2], group_fn=lambda info: info.get("group"))
    trainer.run(num_vector_steps, callback)              # EpisodeEnd / Trained / Checkpointed events, with `member`
    state = trainer.state_dict(); trainer.load_state_dict(state)   # resume bit-for-bit (CPU)
    modules = agent.export_modules(k)                    # member k's {"encoder", "actor", "policy"} for TorchScript

Modules: config (TD7Config), td7 (the agent: the TD7 update of every member as one computation),
networks (one member's SALE encoder, twin critic and actor as torch modules: initial weights and
export), stacked (the K members' networks stacked, their forwards and Adam), replay (grouped LAP
replay of every member), noise (Gaussian / pink, schedules), checkpointing (min-return
assessment), trainer (the loop over a SAME_STEP-autoreset VectorEnv per member).
"""

from pipeline.agent.config import TD7Config
from pipeline.agent.td7 import TD7
from pipeline.agent.trainer import Checkpointed, EpisodeEnd, Event, Trained, Trainer

__all__ = ["TD7Config", "TD7", "Trainer", "EpisodeEnd", "Trained", "Checkpointed", "Event"]
