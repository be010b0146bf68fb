"""The results as DVC shows them, in a 120-column terminal: ``dvc metrics show``, the ``dvc exp show``
recipes of the README, and ``dvc plots show``'s titles and axis labels.

A throw-away DVC project with this checkout's dvc.yaml and params.yaml holds the outputs of a small
evaluation (the ``evaluated`` fixture) and of a stand-in training run; HEAD is one run, the workspace
another (one changed parameter), which is what ``dvc exp show`` compares.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from pipeline.config import compose, dump_params

from ..pipeline._dvc_project import ROOT, subprocess_env, venv_bin

pytestmark = pytest.mark.dvc

COLUMNS = 120
#: The README's recipes: the headline of every experiment, and what an experiment changed.
#: (With several cases DVC names the columns ``metrics/<case>.json:td7.red``: hence the optional prefix.)
HEADLINE_RECIPE = ("exp", "show", "--drop", ".*", "--keep", r"Experiment|(.*:)?(td7|oracle|classical)\.")
#: The second drops the baselines and the dependencies' hashes (columns named by path).
CHANGED_RECIPE = ("exp", "show", "--only-changed", "--keep", "Experiment", "--drop",
                  r"Created|(.*:)?(oracle|classical)\.|(conf|dvclive|evaluation|models|pipeline|plots|processed|raw)\b")


def _stand_in_training(root: Path, case: str) -> None:
    """What train@<case> leaves for DVC: dvclive/<case>.json and each seed's dvclive curves."""
    (root / "dvclive").mkdir(exist_ok=True)
    (root / "dvclive" / f"{case}.json").write_text(json.dumps({"train": {"steps_per_s": 512.3, "return": -80.0},
                                                               "step": 480}))
    for seed in (0, 1):
        curves = root / "dvclive" / case / f"seed_{seed}" / "plots" / "metrics" / "train"
        curves.mkdir(parents=True)
        (curves / "return.tsv").write_text("timestamp\tstep\treturn\n1\t160\t-90.0\n2\t320\t-85.5\n")
        (root / "dvclive" / case / f"seed_{seed}" / "metrics.json").write_text(json.dumps({"train": {"return": -85.5}}))


def _lock(version: str) -> str:
    """A dvc.lock whose dependency hashes end in ``version``: what an experiment that reran the
    evaluation and the report leaves, for ``dvc exp show`` to list as changed columns."""
    def dep(path: str, kind: str = ".dir") -> dict:
        return {"path": path, "hash": "md5", "md5": f"{version:0>32}{kind}", "size": 1, "nfiles": 1}

    stages = {"evaluate@EFE": {"cmd": "python -m pipeline.stages.evaluate EFE",
                               "deps": [dep("models/EFE"), dep("dvclive/EFE.json", ""), dep("processed/reference"),
                                        dep("pipeline/evaluate")]},
              "report": {"cmd": "python -m pipeline.stages.report",
                         "deps": [dep("evaluation"), dep("plots"), dep("conf"), dep("pipeline/config.py", "")]}}
    for stage in stages.values():
        for d in stage["deps"]:
            if not d["md5"].endswith(".dir"):
                d.pop("nfiles")
    return yaml.safe_dump({"schema": "2.0", "stages": stages}, sort_keys=False)


class Dvc:
    def __init__(self, root: Path, env: dict[str, str]):
        self.root, self.env = root, env

    def __call__(self, *args: str) -> str:
        proc = subprocess.run([str(venv_bin() / "dvc"), *args], cwd=self.root, env=self.env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=300)
        assert proc.returncode == 0, f"dvc {' '.join(args)} failed:\n{proc.stdout}"
        return proc.stdout

    def git(self, *args: str) -> None:
        subprocess.run(["git", *args], cwd=self.root, env=self.env, check=True, capture_output=True, timeout=60)


@pytest.fixture(scope="module")
def dvc_project(evaluated, tmp_path_factory) -> tuple[Dvc, dict, dict]:
    """(dvc runner, HEAD's metrics/EFE.json, the workspace's) in a project whose workspace changed
    evaluate.episodes_per_recording and got other headline values."""
    if not (venv_bin() / "dvc").exists():
        pytest.skip(f"no dvc in {venv_bin()}")
    root = tmp_path_factory.mktemp("dvc-views")
    for name in ("dvc.yaml", ".dvcignore"):
        shutil.copy2(ROOT / name, root / name)
    params = compose()
    params["cases"] = ["EFE"]
    (root / "params.yaml").write_text(dump_params(params))
    for sub in ("metrics", "evaluation", "plots"):
        shutil.copytree(evaluated / sub, root / sub)
    _stand_in_training(root, "EFE")
    (root / "dvc.lock").write_text(_lock("1"))
    env = {**subprocess_env(root.parent / "dvc-site-cache"), "COLUMNS": str(COLUMNS), "TERM": "dumb"}
    env.pop("PAGER", None)
    dvc = Dvc(root, env)
    dvc.git("init", "-q")
    dvc("init", "-q")
    dvc.git("add", "-A")
    dvc.git("commit", "-q", "-m", "one run")
    head = json.loads((root / "metrics" / "EFE.json").read_text())
    changed = json.loads(json.dumps(head))
    changed["td7"]["red"] = round(head["td7"]["red"] + 1.25, 2)
    changed["td7"]["dev"] = round(head["td7"]["dev"] - 0.125, 3)
    (root / "metrics" / "EFE.json").write_text(json.dumps(changed))
    params["evaluate"]["episodes_per_recording"] = 3
    (root / "params.yaml").write_text(dump_params(params))
    (root / "dvc.lock").write_text(_lock("2"))
    return dvc, head, changed


def _fits(output: str) -> None:
    too_wide = [line for line in output.splitlines() if len(line) > COLUMNS]
    assert not too_wide, f"lines wider than {COLUMNS} columns:\n" + "\n".join(too_wide)
    assert "…" not in output, f"a column is cut off:\n{output}"


def _values(metrics: dict) -> list[str]:
    return [f"{v:g}" for block in metrics.values() for v in block.values()]


def test_metrics_show_lists_the_headline_of_the_case_in_120_columns(dvc_project):
    dvc, _, workspace = dvc_project
    out = dvc("metrics", "show")
    _fits(out)
    row = next(line for line in out.splitlines() if line.startswith("metrics/EFE.json"))
    for value in _values(workspace):
        assert value in row.split(), (value, out)
    header = out.splitlines()[0].split()
    assert header == ["Path", "classical.dev", "classical.red", "oracle.dev", "oracle.red", "td7.dev", "td7.red", "td7.sps"]


def test_exp_show_headline_recipe_fits_120_columns(dvc_project):
    dvc, head, workspace = dvc_project
    out = dvc(*HEADLINE_RECIPE, "--no-pager")
    _fits(out)
    for name in ("td7.red", "td7.dev", "td7.sps", "oracle.red", "oracle.dev", "classical.red", "classical.dev"):
        assert name in out, out
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines() if line.split()[:1] in (["workspace"], ["master"])}
    assert set(_values(workspace)) <= set(rows["workspace"]), out
    assert set(_values(head)) <= set(rows["master"]), out


def test_exp_show_changed_recipe_shows_the_changed_setting_beside_td7(dvc_project):
    dvc, head, workspace = dvc_project
    out = dvc(*CHANGED_RECIPE, "--no-pager")
    _fits(out)
    assert "evaluate.episodes_per_recording" in out and "td7.red" in out and "oracle.red" not in out, out
    assert "evaluation" not in out.replace("evaluate.", "") and ".dir" not in out, out  # no dependency hashes
    rows = {line.split()[0]: line.split()[1:] for line in out.splitlines() if line.split()[:1] in (["workspace"], ["master"])}
    assert {str(workspace["td7"]["red"]), "3"} <= set(rows["workspace"]), out
    assert {str(head["td7"]["red"]), "2"} <= set(rows["master"]), out


def test_plots_show_titles_and_labels_every_plot(dvc_project):
    dvc, _, _ = dvc_project
    shown = json.loads(dvc("plots", "show", "--json"))
    assert not shown.get("errors"), shown.get("errors")
    plots = shown["data"]
    text = json.dumps(plots)
    assert "train@EFE, training curve of each seed (dvclive)" in text and "environment steps per seed" in text
    assert "evaluate@EFE, one test episode (TD7 first seed)" in text and "first tremor axis angle, deg" in text
    assert "time, s" in text
    evaluation = [k for k in plots if k.startswith("plots/EFE/")]
    assert sorted(Path(k).name for k in evaluation) == ["classical.csv", "none.csv", "oracle.csv", "td7.csv"]
    assert any(k.startswith("dvclive/EFE/seed_1/") and k.endswith("return.tsv") for k in plots), list(plots)


def test_the_readme_recipes_are_what_the_docs_give():
    text = (ROOT / "docs" / "metrics.md").read_text()
    for recipe in (HEADLINE_RECIPE, CHANGED_RECIPE):
        shown = "dvc " + " ".join(f"'{a}'" if any(c in a for c in "|*\\^()") else a for a in recipe)
        assert shown in text, shown
