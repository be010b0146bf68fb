"""Stage ``evaluate@<case>``: the trained controller and the baselines on paired out-of-distribution episodes.

    python -m pipeline.stages.evaluate EFE [--params params.yaml]

Reads ``models/<case>/seed_<s>/controller.pt`` for every seed of ``train.seeds``,
``processed/reference/<subject>.parquet``, ``dvclive/<case>.json`` (training speed, if there) and
params.yaml (``evaluate``, ``sim``, ``train``); writes ``metrics/<case>.json`` (the headline as DVC
metrics), ``evaluation/<case>/`` (summary.json, episodes.csv, arm.gif) and ``plots/<case>/*.csv``
(DVC plots), then prints the headline figures. Metric definitions: docs/metrics.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.evaluate.config import evaluation_params
from pipeline.evaluate.run import evaluate_case, headline_lines, jsonable, write_outputs
from pipeline.stages._cli import parser, run


def main(args: argparse.Namespace) -> None:
    p = evaluation_params(load_params(args.params), args.params)
    ev = evaluate_case(args.case, p, root=args.root, models_dir=args.models, progress=not args.no_progress)
    paths = write_outputs(ev, args.root)
    print("\n".join(headline_lines(jsonable(ev.metrics_json()))))
    print(f"wrote {paths['metrics']}, {paths['evaluation']}/, {paths['plots']}/")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("case", help="tremor axes joined by '-', e.g. EFE or SAA-EFE, or auto (the patient's identified axes)")
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--models", type=Path, default=None, help="models directory (default: <root>/models)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
