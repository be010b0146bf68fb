"""Stage ``report``: the evaluation of every case as one Markdown report with figures.

    python -m pipeline.stages.report [--params params.yaml]

Reads, for every case in ``cases``, ``evaluation/<case>/`` (summary.json, episodes.csv, arm.gif)
and ``plots/<case>/`` (the evaluate stage's outputs), ``dvclive/<case>/`` (the train stage's curves,
when present) and params.yaml; writes ``reports/``
(report.md, PNG figures, arm.gif). The report's header states the configuration: layout,
observation, agent preset, budget, reward weights, seeds, git revision and every setting that
differs from ``experiment=paper_full`` (the paper as written). With ``study.observations`` set it adds
the study's section from ``evaluation/study/<obs>/`` (``pipeline.study.report``); ``--study-sweep``
takes it from a sweep's job directories instead (the study run on a cluster, one job per case).
The report is ``pipeline.report``'s.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.report import write_report
from pipeline.stages._cli import parser, run


def main(args: argparse.Namespace) -> None:
    headline = write_report(load_params(args.params), args.root, args.params, args.study_sweep)
    if headline:
        print(headline)
    print(f"wrote {args.root / 'reports'}/report.md")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--study-sweep", type=Path, default=None, metavar="SWEEP_DIR",
                   help="the study's section from a sweep's job directories (one job per case and observation "
                        "mode, e.g. on a cluster) instead of the DVC study's outputs")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
