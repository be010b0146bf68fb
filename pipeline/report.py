"""The project's report: every case's evaluation as one Markdown document with figures.

``write_report(params, root, source, study_sweep)`` writes ``<root>/reports/`` atomically
(report.md, PNG figures, arm.gif) from, for every case of ``cases``, ``evaluation/<case>/`` and
``plots/<case>/`` (the evaluation's outputs) and ``dvclive/<case>/`` (the training curves, when
present); then the subjects' identified tremor (``processed/tremor/*.json``,
``pipeline.tremor.section``) and, with ``study.observations`` set, the study's section
(``pipeline.study.report``: from ``evaluation/study/<obs>/``, or from a sweep's job directories
with ``study_sweep``). The header states the configuration: layout, observation, agent preset,
budget, reward weights, seeds, git revision and every setting that differs from
``experiment=paper`` (``pipeline.evaluate.provenance``).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.config import compose, section, typed
from pipeline.evaluate import provenance
from pipeline.evaluate import report as R
from pipeline.evaluate.config import EvaluateConfig
from pipeline.evaluate.curves import training_section
from pipeline.evaluate.run import read_evaluation
from pipeline.io import atomic_dir
from pipeline.study.config import study_config
from pipeline.study.report import report_section as study_section
from pipeline.tremor.section import tremor_section


def read_case(root: Path, case: str) -> tuple[dict, pd.DataFrame, dict[str, pd.DataFrame]]:
    """(summary, episode table, per-controller series) of ``case``: ``evaluation/<case>/`` and ``plots/<case>/``."""
    metrics, episodes = read_evaluation(root / "evaluation" / case,
                                        f"case {case!r} was not evaluated (run `dvc repro evaluate@{case}`)")
    series = {p.stem: pd.read_csv(p) for p in sorted((root / "plots" / case).glob("*.csv"))}
    return metrics, episodes, series


def training_curves(root: Path, cases: list[str], out: Path, case_axes: dict[str, str] | None = None) -> str:
    """The training-curve section of the cases logged under ``root/dvclive``, the default budget
    (``train.steps`` composed from conf/ without an experiment) marked on longer runs; ``case_axes``:
    case → the tremor axes it stood for (case auto)."""
    if not (root / "dvclive").is_dir():
        return ""
    return training_section(root / "dvclive", cases, out, int(compose()["train"]["steps"]), case_axes)


def case_report(root: Path, cases: list[str], out: Path, evaluate, setup) -> tuple[str, dict]:
    """The report of the per-case stages' evaluations (figures into ``out``); returns its Markdown and
    the cases' summaries (keyed by the tremor axes a case stood for)."""
    controllers = list(evaluate.controllers)
    metrics, episodes, series, labels = {}, [], {}, {}
    for case in cases:
        m, eps, s = read_case(root, case)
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


def write_report(params: dict[str, Any], root: Path = Path("."), source: str | Path = "params.yaml",
                 study_sweep: Path | None = None) -> str:
    """Write ``<root>/reports/`` (module docstring); returns the headline table of the cases (empty
    when ``cases`` is)."""
    cases = list(section(params, "cases", source))
    evaluate = typed(EvaluateConfig, section(params, "evaluate", source), source, "evaluate")
    study = study_config(params, source)
    setup = provenance.describe(params, root)  # what the run's params.yaml changes against the paper's

    with atomic_dir(root / "reports") as out:
        out.chmod(0o755)
        metrics: dict = {}
        if cases:
            text, metrics = case_report(root, cases, out, evaluate, setup)
        else:  # a study only (experiment=study): its section follows the configuration
            text = "\n".join(["# Evaluation report", "", *provenance.markdown_lines(setup)])
        case_axes = {m["case"]: m.get("axes") or m["case"] for m in metrics.values()}  # case auto: its axes
        training = training_curves(root, cases, out, case_axes) if cases else ""
        if training:  # each case's training curves (pipeline.evaluate.curves)
            text = text.rstrip("\n") + "\n\n" + training
        tremor_docs = sorted((root / "processed" / "tremor").glob("*.json"))
        if tremor_docs:  # the subjects' identified tremor (pipeline.tremor.section)
            text = text.rstrip("\n") + "\n\n" + tremor_section(tremor_docs, out, metrics)[0]
        study_text = study_section(study, evaluate.controllers, root, out, study_sweep)
        if study_text:  # every case × observation mode (pipeline.study.report)
            text = text.rstrip("\n") + "\n\n" + study_text
        (out / "report.md").write_text(text)
    return R.headline_table(metrics, setup.layout) if metrics else ""
