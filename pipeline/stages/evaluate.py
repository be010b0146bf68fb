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
from pipeline.stages._cli import parser, run


def headline_lines(metrics: dict) -> list[str]:
    """One line per controller: IQM [95 % CI] of the tremor-band power removed per tremor axis, of the
    voluntary deviation, hand tremor and mean force; TD7's probabilities of improvement."""
    axes = (metrics.get("axes") or metrics["case"]).split("-")  # case auto: the patient's axes
    seeds = metrics.get("train_seeds") or []
    iqm = metrics["statistics"]["iqm"]
    named = metrics["case"] + (f" = {metrics['axes']}" if metrics.get("axes", metrics["case"]) != metrics["case"] else "")
    lines = [f"case {named} ({metrics['ranges']} ranges, {metrics['episodes_per_recording']} episode(s) × "
             f"{len(metrics['recordings'])} recording(s); TD7 seeds {seeds}); IQM [95 % CI] over seeds × episodes:"]

    def f(d: dict | None, digits: int = 1) -> str:
        if not d or d.get("iqm") is None:
            return "–"
        return f"{d['iqm']:.{digits}f} [{d['ci_low']:.{digits}f}, {d['ci_high']:.{digits}f}]"

    for ctrl, st in iqm.items():
        power = ", ".join(f"{j} {f(st.get(f'power_reduction_pct_{j}'))} %" for j in axes)
        lines.append(f"  {ctrl:>9}: tremor-band power removed {power}; voluntary deviation "
                     f"{f(st['voluntary_deviation_deg'], 2)}°; hand tremor RMS reduced {f(st['hand_tremor_reduction_pct'])} %; "
                     f"mean force {f(st['force_mean_n'])} N; diverged {metrics['controllers'][ctrl]['diverged_pct']:.0f} %")
    for name, block in metrics["statistics"]["improvement"].items():
        parts = [f"{col} {d['p']:.2f} [{d['ci_low']:.2f}, {d['ci_high']:.2f}]" for col, d in block.items()
                 if d.get("p") is not None]
        lines.append(f"  P(improvement) {name.replace('_', ' ')}: " + "; ".join(parts))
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
    p.add_argument("case", help="tremor axes joined by '-', e.g. EFE or SAA-EFE, or auto (the patient's identified axes)")
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--models", type=Path, default=None, help="models directory (default: <root>/models)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
