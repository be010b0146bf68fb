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
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import pandas as pd

from pipeline.config import load_params, section
from pipeline.stages._cli import parser, run


def _read_case(root: Path, case: str) -> tuple[dict, pd.DataFrame, dict[str, pd.DataFrame]]:
    from pipeline.evaluate.run import read_evaluation

    metrics, episodes = read_evaluation(root / "evaluation" / case,
                                        f"case {case!r} was not evaluated (run `dvc repro evaluate@{case}`)")
    series = {p.stem: pd.read_csv(p) for p in sorted((root / "plots" / case).glob("*.csv"))}
    return metrics, episodes, series


def _training_curves(root: Path, cases: list[str], out: Path, case_axes: dict[str, str] | None = None) -> str:
    """The training-curve section of the cases logged under ``root/dvclive``, the default budget
    (``train.steps`` composed from conf/ without an experiment) marked on longer runs; ``case_axes``:
    case → the tremor axes it stood for (case auto)."""
    from pipeline.config import compose
    from pipeline.evaluate.curves import training_section

    if not (root / "dvclive").is_dir():
        return ""
    return training_section(root / "dvclive", cases, out, int(compose()["train"]["steps"]), case_axes)


def _case_report(root: Path, cases: list[str], out: Path, evaluate, setup) -> tuple[str, dict]:
    """The report of the per-case stages' evaluations (figures into ``out``); returns its Markdown and
    the cases' summaries (keyed by the tremor axes a case stood for)."""
    from pipeline.evaluate import provenance
    from pipeline.evaluate import report as R

    controllers = list(evaluate.controllers)
    metrics, episodes, series, labels = {}, [], {}, {}
    for case in cases:
        m, eps, s = _read_case(root, case)
        labels[case] = m.get("axes") or case  # case auto: reported under the tremor axes it stood for
        metrics[labels[case]], series[labels[case]] = m, s
        episodes.append(eps)
    table = pd.concat(episodes, ignore_index=True)
    focus_case = "EFE" if "EFE" in cases else cases[0]  # the paper's Fig. 5 and 6 use the elbow case
    focus = labels[focus_case]
    figures = [("Tremor suppression per case (cf. the paper's Fig. 4)", "suppression_per_case.png"),
               (f"Suppression per movement, case {focus} (cf. Fig. 5)", f"per_movement_{focus}.png")]
    figures.append(("Performance profile of every controller over all cases (rliable)", "performance_profile.png"))
    R.figure_suppression_per_case(table, out / figures[0][1], controllers)
    R.figure_per_movement(table, focus, out / figures[1][1], controllers)
    R.figure_performance_profile(table, out / figures[2][1], controllers, evaluate.bootstrap_reps, evaluate.seed)
    if series[focus]:
        figures.append((f"Trajectory and torques, case {focus} (cf. Fig. 6)", f"trajectory_{focus}.png"))
        R.figure_trajectory(series[focus], focus, out / figures[-1][1])
    gif = None
    source_gif = root / "evaluation" / focus_case / "arm.gif"
    if source_gif.exists():
        gif = "arm.gif"
        shutil.copyfile(source_gif, out / gif)
    return R.markdown(metrics, figures, gif, provenance.markdown_lines(setup), setup.layout), metrics


def main(args: argparse.Namespace) -> None:
    from pipeline.config import typed
    from pipeline.evaluate import provenance
    from pipeline.evaluate import report as R
    from pipeline.evaluate.config import EvaluateConfig
    from pipeline.io import atomic_dir
    from pipeline.study.report import report_section as study_section

    params = load_params(args.params)
    cases = list(section(params, "cases", args.params))
    evaluate = typed(EvaluateConfig, section(params, "evaluate", args.params), args.params, "evaluate")
    root = args.root
    setup = provenance.describe(params, root)

    with atomic_dir(root / "reports") as out:
        out.chmod(0o755)
        metrics: dict = {}
        if cases:
            text, metrics = _case_report(root, cases, out, evaluate, setup)
        else:  # a study only (experiment=study): its section follows the configuration
            text = "\n".join(["# Evaluation report", "", *provenance.markdown_lines(setup)])
        case_axes = {m["case"]: m.get("axes") or m["case"] for m in metrics.values()}  # case auto: its axes
        training = _training_curves(root, cases, out, case_axes) if cases else ""
        if training:  # each case's training curves (pipeline.evaluate.curves)
            text = text.rstrip("\n") + "\n\n" + training
        tremor_docs = sorted((root / "processed" / "tremor").glob("*.json"))
        if tremor_docs:  # the subjects' identified tremor (pipeline.tremor.section)
            from pipeline.tremor.section import tremor_section

            text = text.rstrip("\n") + "\n\n" + tremor_section(tremor_docs, out, metrics)[0]
        study = study_section(params, root, out, args.params, args.study_sweep)
        if study:  # every case × observation mode (pipeline.study.report)
            text = text.rstrip("\n") + "\n\n" + study
        (out / "report.md").write_text(text)
    if metrics:
        print(R.headline_table(metrics, setup.layout))
    print(f"wrote {root / 'reports'}/report.md")


def cli(argv: list[str] | None = None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--root", type=Path, default=Path("."), help="project directory (inputs and outputs)")
    p.add_argument("--study-sweep", type=Path, default=None, metavar="SWEEP_DIR",
                   help="the study's section from a sweep's job directories (one job per case and observation "
                        "mode, e.g. on a cluster) instead of the DVC study's outputs")
    return run(main, p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
