"""Stage ``train@<case>``: train a TD7 controller for one tremor case, resumably.

    python -m pipeline.stages.train EFE [--params params.yaml]

Reads ``processed/reference/<subject>.parquet`` (``train.subjects`` or ``data.subjects``) and
params.yaml; resumes from and checkpoints to ``checkpoints/<case>/state.pt``; logs training curves
with dvclive to ``dvclive/<case>/``; writes ``models/<case>/`` (actor.pt, encoder.pt,
controller.pt, config.yaml) atomically when the budget is done.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.stages._cli import parser, run
from pipeline.train.export import write_model_dir
from pipeline.train.run import train


def train_case(case: str, params: dict, models_dir: Path, checkpoints_dir: Path, live_dir: Path,
               source: str | Path = "params.yaml", progress: bool = True) -> Path:
    """Train ``case`` (resuming from ``checkpoints_dir/<case>``), write ``models_dir/<case>/``, return it.

    The training-state checkpoint exists only to resume an interrupted run: once the model directory
    is written it is deleted, so a later run with other settings starts afresh instead of meeting a
    checkpoint of a different configuration.
    """
    checkpoint_dir = Path(checkpoints_dir) / case
    outcome = train(case, params, checkpoint_dir=checkpoint_dir, live_dir=Path(live_dir) / case,
                    source=source, progress=progress)
    s = outcome.setup
    resolved = {
        "case": case,
        "seed": params.get("seed"),
        "train": dataclasses.asdict(s.cfg),
        "agent": dataclasses.asdict(s.agent_cfg),
        "sim": params.get("sim", {}),
        "references": [r.name for r in s.references],
        "obs_dim": s.spec["obs_dim"],
        "action_dim": s.spec["action_dim"],
        "env_steps": outcome.env_steps,
        "training_steps": outcome.training_steps,
        "device": str(s.device),
    }
    path = write_model_dir(Path(models_dir) / case, s.agent, s.env, resolved)
    shutil.rmtree(checkpoint_dir, ignore_errors=True)
    return path


def main(args: argparse.Namespace) -> None:
    params = load_params(args.params)
    path = train_case(args.case, params, args.models, args.checkpoints, args.live, source=args.params,
                      progress=not args.no_progress)
    print(f"wrote {path}/")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("case", help="tremor axes joined by '-', e.g. EFE or SAA-EFE")
    p.add_argument("--models", type=Path, default=Path("models"))
    p.add_argument("--checkpoints", type=Path, default=Path("checkpoints"))
    p.add_argument("--live", type=Path, default=Path("dvclive"))
    p.add_argument("--no-progress", action="store_true", help="no progress bar (logs only)")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
