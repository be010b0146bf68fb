"""Which tremor path a subject's sensors allow, and what the wrist path reads from the ingest table.

``tremor_paths(segments)``: the joint-angle path (``pipeline.tremor.identify``) needs the
upper_arm and forearm sensors (the reference stage's joint angles); the wrist path
(``pipeline.tremor.wrist``) needs one distal sensor, the ``wrist`` one, else the ``hand`` one. A
subject with both gets both (the joint path's document with the wrist path's under ``wrist``).

``wrist_recordings(table, meta, segment, files)``: every recording of the processed IMU table
(``pipeline.imu.ingest``: every task, the four movements, rest and free-form ones alike) as a
``WristRecording`` of that segment's sensor: t (s from 0, the table's uniform rate), gyro
(rad/s) and accelerometer (m/s², specific force; None where the table has none), sensor frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import DataError
from pipeline.imu.ingest import imu_columns, segments_in
from pipeline.tremor.wrist import WristRecording

#: The segments whose sensors give the joint angles (pipeline.imu.reference).
ARM_SEGMENTS: tuple[str, ...] = ("upper_arm", "forearm")
#: The wrist path's sensor, in order of preference: a wrist band, else a sensor on the back of the hand.
DISTAL_SEGMENTS: tuple[str, ...] = ("wrist", "hand")


@dataclass(frozen=True)
class TremorPaths:
    """What the tremor stage runs for one subject: the joint path, and the wrist path's segment (None: not run)."""

    joints: bool
    distal: str | None

    def describe(self) -> str:
        parts = (["joint angles (upper_arm, forearm)"] if self.joints else []) + ([f"the {self.distal} sensor"] if self.distal else [])
        return " and ".join(parts) or "nothing"


def tremor_paths(segments: tuple[str, ...] | list[str]) -> TremorPaths:
    """The paths the sensors on ``segments`` allow (module docstring)."""
    present = set(segments)
    return TremorPaths(set(ARM_SEGMENTS) <= present, next((s for s in DISTAL_SEGMENTS if s in present), None))


def wrist_recordings(table: pd.DataFrame, meta: dict[str, Any], segment: str, files: dict[str, Path],
                     source: str | Path) -> list[WristRecording]:
    """The recordings of ``table`` (module docstring) in table order; ``files``: recording name ->
    its raw file (named in the wrist path's errors); DataError naming ``source`` (the table) where
    the segment has no gyro columns."""
    if segment not in segments_in(table) or not set(imu_columns(segment, "gyr")) <= set(table.columns):
        raise DataError(source, f"no {segment} gyro columns ({', '.join(imu_columns(segment, 'gyr'))})")
    rate = float(meta["sample_rate_hz"])
    acc_cols, gyr_cols = imu_columns(segment, "acc"), imu_columns(segment, "gyr")
    has_acc = set(acc_cols) <= set(table.columns)
    out = []
    for name, g in table.groupby("recording", sort=False):
        out.append(WristRecording(
            name=str(name), t=g["t"].to_numpy(dtype=float), gyr_rad_s=g[gyr_cols].to_numpy(dtype=float),
            acc_m_s2=g[acc_cols].to_numpy(dtype=float) if has_acc else None, rate_hz=rate,
            task=str(g["movement"].iloc[0]), take=int(g["take"].iloc[0]), source=files.get(str(name), source),
        ))  # fmt: skip
    return out


def sensor_of(meta: dict[str, Any], segment: str) -> dict[str, Any]:
    """What the table's metadata says of the segment's sensor (id, segment)."""
    return {"id": (meta.get("sensors") or {}).get(segment, {}).get("id"), "segment": segment}

