"""Simulation: coupled arm anatomy, tremor, cable exoskeleton, gymnasium environments, baselines."""
