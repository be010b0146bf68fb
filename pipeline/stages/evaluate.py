"""Stage ``evaluate@<case>``: the trained controller and the baselines on paired out-of-distribution episodes.

    python -m pipeline.stages.evaluate EFE [--params params.yaml]

Reads ``models/<case>/controller.pt``, ``processed/reference/<subject>.parquet`` and params.yaml
(``evaluate``, ``sim``); writes ``metrics/<case>.json`` (DVC metrics), ``evaluation/<case>/``
(episodes.csv, arm.gif) and ``plots/<case>/*.csv`` (DVC plots), then prints the headline figures.
Metric definitions: docs/metrics.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.config import load_params
from pipeline.stages._cli import parser, run


def headline_lines(metrics: dict) -> list[str]:
    """One line per controller: tremor-band power reduction per tremor axis, voluntary deviation, force."""
    axes = metrics["case"].split("-")
    lines = [f"case {metrics['case']} ({metrics['ranges']} ranges, {metrics['episodes_per_recording']} episode(s) × "
             f"{len(metrics['recordings'])} recording(s)); median [q1, q3] over episodes:"]

    def f(d: dict | None, digits: int = 1) -> str:
        if not d or d.get("median") is None:
            return "–"
        return f"{d['median']:.{digits}f} [{d['q1']:.{digits}f}, {d['q3']:.{digits}f}]"

    for ctrl, c in metrics["controllers"].items():
        power = ", ".join(f"{j} {f(c.get(f'power_reduction_pct_{j}'))} %" for j in axes)
        lines.append(f"  {ctrl:>9}: tremor-band power removed {power}; hand tremor RMS reduced {f(c['hand_tremor_reduction_pct'])} %; "
                     f"voluntary deviation {f(c['voluntary_deviation_deg'], 2)}°; off-axis torque "
                     f"{f(c['off_axis_torque_mean_nm'], 2)} N·m; mean force {f(c['force_mean_n'])} N; "
                     f"diverged {c['diverged_pct']:.0f} %")
    td7 = metrics["controllers"].get("td7")
    if metrics["case"] == "EFE" and td7:
        p, v = td7["power_reduction_pct_EFE"]["median"], td7["voluntary_deviation_deg"]["median"]
        met = p is not None and v is not None and p >= 70.0 and v <= 1.0
        lines.append(f"  target (TD7 removes ≥ 70 % of the EFE tremor-band power with ≤ 1° voluntary deviation, "
                     f"medians): {'met' if met else 'NOT met'}")
    return lines


def main(args: argparse.Namespace) -> None:
    from pipeline.evaluate.run import evaluate_case, jsonable, write_outputs

    params = load_params(args.params)
    ev = evaluate_case(args.case, params, root=args.root, models_dir=args.models, source=args.params,
                       progress=not args.no_progress)
    paths = write_outputs(ev, args.root)
    print("\n".join(headline_lines(jsonable(ev.metrics_json()))))
    print(f"wrote {paths['metrics']}, {paths['evaluation']}/, {paths['plots']}/")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("case", help="tremor axes joined by '-', e.g. EFE or SAA-EFE")
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--models", type=Path, default=None, help="models directory (default: <root>/models)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
