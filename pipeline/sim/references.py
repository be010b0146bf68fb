"""Reference trajectories for the environment: ``processed/reference/<subject>.parquet`` → ``Reference``.

Schema (data contract, one row per simulation step at ``rate_hz``, 40 Hz by default):
``subject, recording, movement, take, step (int from 0), t (s)``, ``SFE_deg, SAA_deg, SEIR_deg,
EFE_deg, FPS_deg``; parquet metadata (``pipeline.io.write_parquet``) ``{"rate_hz", "source",
"subject"}``. Each (subject, recording) becomes one ``Reference`` with ``q_ref`` [T, 7] in rad in
the joint order of ``pipeline.arm.JOINTS`` (wrist WFE, WRUD zero). Every distinct ``movement``
value across the loaded files is one *movement group* (int, in sorted name order): the agent keeps
one replay sub-buffer per group.

``make_reference_parquet(tmp_path, ...)`` writes a synthetic file of the same schema, so tests and
benchmarks run before the data stages have produced anything.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from pipeline.arm import MEASURED_JOINTS, N_JOINTS
from pipeline.errors import DataError
from pipeline.io import read_parquet_metadata, write_parquet

ANGLE_COLUMNS: tuple[str, ...] = tuple(f"{j}_deg" for j in MEASURED_JOINTS)
KEY_COLUMNS: tuple[str, ...] = ("subject", "recording", "movement", "take", "step", "t")
MOVEMENTS: tuple[str, ...] = ("shoulder_flexion", "shoulder_abduction", "shoulder_rotation", "elbow_flexion")
MIN_STEPS = 3


@dataclass(frozen=True)
class Reference:
    """One reference recording: the voluntary joint trajectory an episode follows start to end.

    ``q_ref`` [T, 7] rad (order ``pipeline.arm.JOINTS``); ``qd_ref`` [T, 7] rad/s (central
    differences); ``dt`` s per step; ``group`` the movement group id.
    """

    name: str
    subject: str
    recording: str
    movement: str
    group: int
    q_ref: np.ndarray
    dt: float

    @property
    def n_samples(self) -> int:
        return int(self.q_ref.shape[0])

    @property
    def qd_ref(self) -> np.ndarray:
        return np.gradient(self.q_ref, self.dt, axis=0)


def _read_one(path: Path) -> tuple[pd.DataFrame, float]:
    if not path.exists():
        raise DataError(path, "reference file not found")
    try:
        df = pd.read_parquet(path)
        meta = read_parquet_metadata(path)
    except Exception as exc:  # pyarrow raises several types for a corrupt file
        raise DataError(path, f"cannot read parquet: {exc}") from None
    missing = [c for c in KEY_COLUMNS + ANGLE_COLUMNS if c not in df.columns]
    if missing:
        raise DataError(path, f"missing columns {missing}")
    if df.empty:
        why = meta.get("empty_reason", "the table has no rows")
        raise DataError(path, f"no reference recordings ({why}): this subject cannot be trained or evaluated on; "
                              "list only subjects with references in train.subjects")
    if "rate_hz" not in meta:
        raise DataError(path, "parquet metadata lacks 'rate_hz'")
    rate = float(meta["rate_hz"])
    if not np.isfinite(rate) or rate <= 0:
        raise DataError(path, f"metadata rate_hz={meta['rate_hz']!r} is not a positive number")
    angles = df[list(ANGLE_COLUMNS)].to_numpy(dtype=float)
    if not np.isfinite(angles).all():
        row, col = np.argwhere(~np.isfinite(angles))[0]
        raise DataError(path, f"column {ANGLE_COLUMNS[col]} row {row}: not a finite number")
    return df, rate


def has_references(path: str | Path) -> bool:
    """Whether the reference table at ``path`` has recordings (a subject without arm sensors or
    movement recordings has an empty one); DataError naming the file where it is missing or unreadable."""
    path = Path(path)
    if not path.exists():
        raise DataError(path, "reference file not found (run the reference stage for this subject)")
    try:
        return pq.ParquetFile(path).metadata.num_rows > 0
    except Exception as exc:  # pyarrow raises several types for a corrupt file
        raise DataError(path, f"cannot read parquet: {exc}") from None


def load_references(paths: str | Path | Iterable[str | Path]) -> list[Reference]:
    """References from reference parquet files (or a directory of ``*.parquet``), sorted by name.

    Raises DataError naming the file for a missing/corrupt file, missing columns, a table without
    rows (a subject without arm sensors or movement recordings: its ``empty_reason``), non-finite angles,
    a step column that is not 0, 1, 2 ... within a recording, fewer than 3 steps, or files whose
    ``rate_hz`` differ (the environment has one step length).
    """
    if isinstance(paths, (str, Path)) and Path(paths).is_dir():
        files = sorted(Path(paths).glob("*.parquet"))
        if not files:
            raise DataError(paths, "no reference parquet files in this directory")
    else:
        files = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not files:
        raise DataError(None, "no reference files given")

    rows: list[tuple[str, str, str, str, np.ndarray, float]] = []
    rate0: tuple[float, Path] | None = None
    for path in files:
        df, rate = _read_one(path)
        if rate0 is None:
            rate0 = (rate, path)
        elif not np.isclose(rate, rate0[0]):
            raise DataError(path, f"rate_hz={rate} differs from {rate0[0]} of {rate0[1]}")
        for (subject, recording), g in df.groupby(["subject", "recording"], sort=True):
            g = g.sort_values("step")
            steps = g["step"].to_numpy()
            if not np.array_equal(steps, np.arange(len(g))):
                raise DataError(path, f"recording {recording}: column step is not 0, 1, 2 ... (got {steps[:5]}...)")
            if len(g) < MIN_STEPS:
                raise DataError(path, f"recording {recording}: {len(g)} steps, need at least {MIN_STEPS}")
            movements = g["movement"].unique()
            if len(movements) != 1:
                raise DataError(path, f"recording {recording}: several movement values {list(movements)}")
            q = np.zeros((len(g), N_JOINTS))
            q[:, : len(MEASURED_JOINTS)] = np.deg2rad(g[list(ANGLE_COLUMNS)].to_numpy(dtype=float))
            rows.append((str(subject), str(recording), str(movements[0]), f"{subject}/{recording}", q, 1.0 / rate))

    groups = {m: i for i, m in enumerate(sorted({r[2] for r in rows}))}
    refs = [Reference(name, subj, rec, mov, groups[mov], q, dt) for subj, rec, mov, name, q, dt in rows]
    return sorted(refs, key=lambda r: r.name)


def movement_groups(references: Sequence[Reference]) -> list[str]:
    """Movement names indexed by group id."""
    names: dict[int, str] = {r.group: r.movement for r in references}
    return [names[i] for i in sorted(names)]


def synthetic_angles_deg(movement: str, t: np.ndarray) -> np.ndarray:
    """A smooth voluntary movement [T, 5] in deg (SFE..FPS): one out-and-back over the recording."""
    phase = 0.5 * (1.0 - np.cos(2.0 * np.pi * t / t[-1]))  # 0 → 1 → 0
    q = np.zeros((t.size, len(MEASURED_JOINTS)))
    q[:, 3] = 20.0  # a slightly flexed elbow at rest
    if movement == "shoulder_flexion":
        q[:, 0] = 80.0 * phase
    elif movement == "shoulder_abduction":
        q[:, 1] = -70.0 * phase
    elif movement == "shoulder_rotation":
        q[:, 3] = 90.0
        q[:, 2] = 50.0 * phase - 25.0
    elif movement == "elbow_flexion":
        q[:, 3] = 20.0 + 100.0 * phase
    else:
        raise ValueError(f"unknown movement {movement!r}")
    return q


def make_reference_parquet(
    tmp_path: str | Path,
    subject: str = "S01",
    movements: Sequence[str] = MOVEMENTS,
    takes: int = 2,
    n_steps: int | Sequence[int] = (240, 300),
    rate_hz: float = 40.0,
) -> Path:
    """Write ``<tmp_path>/<subject>.parquet`` in the reference schema; returns its path.

    One recording per (movement, take), ``<movement>_<take>``; take k has ``n_steps[k % len]``
    steps (an int: all equal), so recordings of unequal length are the default.
    """
    lengths = [n_steps] if isinstance(n_steps, int) else list(n_steps)
    frames = []
    for movement in movements:
        for take in range(1, takes + 1):
            n = int(lengths[(take - 1) % len(lengths)])
            t = np.arange(n) / rate_hz
            df = pd.DataFrame(
                {
                    "subject": subject,
                    "recording": f"{movement}_{take}",
                    "movement": movement,
                    "take": take,
                    "step": np.arange(n),
                    "t": t,
                }
            )
            df[list(ANGLE_COLUMNS)] = synthetic_angles_deg(movement, t)
            frames.append(df)
    path = Path(tmp_path) / f"{subject}.parquet"
    write_parquet(pd.concat(frames, ignore_index=True), path, {"rate_hz": rate_hz, "source": "truth", "subject": subject})
    return path


__all__ = ["Reference", "load_references", "make_reference_parquet", "movement_groups"]
