"""Every stage of dvc.yaml depends on all the code it runs, named as whole packages.

Each stage's module (``python -m pipeline.stages.<stage>`` in its ``cmd``) is imported in a fresh
interpreter (forked, one per stage, from one that has loaded the heavy third-party libraries but no
module of ``pipeline``); every module of ``pipeline`` it loads must lie in one of the stage's code deps (the
``pipeline/...`` paths of ``deps``; a ``foreach`` stage's ``${item}`` paths are data). Code deps are
whole packages (``pipeline/sim``), top-level modules (``pipeline/arm.py``) or stage scripts, and
each is used, so that a change in any module a stage runs reruns it and no other change does.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: Imports the heavy third-party libraries once (some 4 s together; they load no ``pipeline`` module),
#: then per stage module in argv forks a child that imports it and reports the files of the
#: ``pipeline`` modules then loaded: {module: files} or {module: {"error": traceback}}, as JSON.
LOADED = """
import importlib, json, os, sys, traceback
import matplotlib.pyplot, numpy, pandas, scipy.linalg, scipy.signal, scipy.spatial, torch, dvclive  # noqa: F401
assert not [k for k in sys.modules if k == "pipeline" or k.startswith("pipeline.")]
out = {}
for module in sys.argv[1:]:
    r, w = os.pipe()
    if os.fork() == 0:
        os.close(r)
        try:
            importlib.import_module(module)
            got = sorted({m.__file__ for k, m in list(sys.modules.items())
                          if (k == "pipeline" or k.startswith("pipeline.")) and getattr(m, "__file__", None)})
        except BaseException:
            got = {"error": traceback.format_exc()}
        with os.fdopen(w, "w") as f:
            json.dump(got, f)
        os._exit(0)
    os.close(w)
    with os.fdopen(r) as f:
        out[module] = json.load(f)
    os.wait()
print(json.dumps(out))
"""


def stages() -> dict[str, tuple[str, list[str]]]:
    """stage name → (its module, its deps) from dvc.yaml (``foreach`` stages by their template)."""
    out = {}
    for name, stage in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].items():
        body = stage.get("do", stage)
        match = re.search(r"python -m (pipeline\.stages\.\w+)", body["cmd"])
        assert match, f"stage {name}: cmd {body['cmd']!r} does not run a pipeline.stages module"
        out[name] = match.group(1), [d if isinstance(d, str) else next(iter(d)) for d in body.get("deps", [])]
    return out


def code_deps(deps: list[str]) -> list[str]:
    return [d.rstrip("/") for d in deps if d.startswith("pipeline") and "${" not in d]


@cache
def loaded_by_every_stage() -> dict[str, list[str]]:
    """stage module → the files of the ``pipeline`` modules importing it loads (relative to the root)."""
    modules = sorted({m for m, _ in stages().values()})
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", LOADED, *modules], cwd=ROOT, env=env, text=True,
                          capture_output=True, timeout=300)
    assert proc.returncode == 0, f"importing the stages failed:\n{proc.stderr}"
    out = {}
    for m, files in json.loads(proc.stdout).items():
        assert isinstance(files, list), f"importing {m} failed:\n{files['error']}"
        out[m] = [Path(f).resolve().relative_to(ROOT).as_posix() for f in files]
    return out


def holds_code(path: str) -> bool:
    """False for a module that is nothing but its docstring (a package's ``__init__.py``)."""
    body = ast.parse((ROOT / path).read_text()).body
    return not (len(body) == 0 or (len(body) == 1 and isinstance(body[0], ast.Expr)
                                   and isinstance(body[0].value, ast.Constant)))


def covers(dep: str, path: str) -> bool:
    return path == dep or path.startswith(dep + "/")


STAGES = stages()


@pytest.mark.parametrize("name", sorted(STAGES))
def test_the_stage_depends_on_every_module_it_loads(name):
    module, deps = STAGES[name]
    code = code_deps(deps)
    missing = [f for f in loaded_by_every_stage()[module] if holds_code(f) and not any(covers(d, f) for d in code)]
    assert not missing, f"dvc.yaml stage {name} runs {module}, which loads modules none of its deps names: {missing}"


@pytest.mark.parametrize("name", sorted(STAGES))
def test_the_stage_names_whole_packages_and_only_code_it_runs(name):
    module, deps = STAGES[name]
    loaded = loaded_by_every_stage()[module]
    for dep in code_deps(deps):
        parts = dep.split("/")
        whole = (len(parts) == 2 and (ROOT / dep).is_dir() and parts[1] != "stages") or (
            dep.endswith(".py") and (ROOT / dep).is_file() and (len(parts) == 2 or parts[1] == "stages"))
        assert whole, f"dvc.yaml stage {name}: {dep} is not a package of pipeline/, a top-level module or a stage script"
        assert any(covers(dep, f) for f in loaded), f"dvc.yaml stage {name}: {module} loads nothing of {dep}"


def test_the_check_sees_a_missing_package():
    module, deps = STAGES["train"]
    loaded = loaded_by_every_stage()[module]
    without_sim = [d for d in code_deps(deps) if d != "pipeline/sim"]
    assert [f for f in loaded if holds_code(f) and not any(covers(d, f) for d in without_sim)]
    assert not holds_code("pipeline/__init__.py") and holds_code("pipeline/sim/__init__.py")
