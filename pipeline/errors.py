"""Errors that a stage reports to the user as one clear line and a non-zero exit."""

from __future__ import annotations

from pathlib import Path


class PipelineError(Exception):
    """A problem with the user's input or configuration; the message names the file and the problem."""

    def __init__(self, source: str | Path | None, problem: str):
        self.source = str(source) if source is not None else None
        self.problem = problem
        super().__init__(f"{self.source}: {problem}" if self.source else problem)


class DataError(PipelineError):
    """Malformed, truncated, inconsistent or physically implausible recording data."""


class ConfigError(PipelineError):
    """Unknown key, wrong type or impossible value in a configuration."""
