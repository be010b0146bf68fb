"""Simulation: coupled arm anatomy, tremor, cable exoskeleton, gymnasium environments, baselines.

``import pipeline.sim`` registers ``TremorExo-v0`` (``pipeline.sim.env.TremorExoEnv``) with gymnasium.
"""

from gymnasium.envs.registration import register, registry

if "TremorExo-v0" not in registry:
    register(id="TremorExo-v0", entry_point="pipeline.sim.env:TremorExoEnv")
