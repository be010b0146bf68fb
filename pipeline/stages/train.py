"""Stage ``train@<case>``: train TD7 controllers for one tremor case, one per training seed, resumably.

    python -m pipeline.stages.train EFE [--params params.yaml]

Reads ``processed/reference/<subject>.parquet`` (``train.subjects`` or ``data.subjects``) and
params.yaml; trains every seed of ``train.seeds`` together in this one process (one batched agent,
each seed with its own environments); resumes from and checkpoints to ``checkpoints/<case>/state.pt``;
logs each seed's training curves with dvclive to ``dvclive/<case>/seed_<s>/`` and a compact summary
(the last logged figures, median over seeds) to ``dvclive/<case>.json``; writes
``models/<case>/seed_<s>/`` (actor.pt, encoder.pt, controller.pt, config.yaml) for every seed,
the whole ``models/<case>/`` atomically, when the budget is done (``pipeline.train.case``). With ``train.generic_baseline``
(a patient's tremor, ``sim.tremor.source: patient``) the same seeds are trained once more, in the
same batch, on the generic tremor ranges: ``models/<case>/generic/seed_<s>/``,
``dvclive/<case>/generic/seed_<s>/`` and the ``generic`` block of ``dvclive/<case>.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.stages._cli import parser, run
from pipeline.train.case import train_case
from pipeline.train.config import training_params


def main(args: argparse.Namespace) -> None:
    p = training_params(load_params(args.params), args.params)
    path = train_case(args.case, p, args.models, args.checkpoints, args.live, progress=not args.no_progress)
    print(f"wrote {', '.join(str(p) + '/' for p in sorted(path.iterdir()))}")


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
