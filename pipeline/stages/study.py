"""Stage ``study@<observation>``: every case of ``study.cases`` × ``train.seeds``, trained and evaluated.

    python -m pipeline.stages.study paper [--params params.yaml]

Reads ``processed/reference/<subject>.parquet`` and params.yaml; trains with the observation mode
``sim.env.observation.mode = <observation>`` in ``study.workers`` processes (``pipeline.study.run``)
and writes ``models/study/<obs>/``, ``dvclive/study/<obs>/``, ``evaluation/study/<obs>/``,
``metrics/<obs>/`` and ``plots/study/<obs>/``; prints each case's headline.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.stages._cli import parser, run
from pipeline.study.config import study_params
from pipeline.study.run import run_study


def main(args: argparse.Namespace) -> None:
    p = study_params(load_params(args.params), args.params)
    summary = run_study(p, args.observation, args.root, args.checkpoints)
    for w in summary["workers"]:
        print(f"worker {'+'.join(w['cases'])}: {w['members']} members, training {w['train_s']:.0f} s, "
              f"evaluation {w['evaluate_s']:.0f} s")
    print(f"study/{args.observation}: {len(summary['cases'])} cases in {summary['wall_s']:.0f} s")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("observation", help="observation mode: paper or sensor")
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--checkpoints", type=Path, default=Path("checkpoints"))
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
