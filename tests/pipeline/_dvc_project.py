"""A throw-away copy of the project as a clean clone has it, and commands run inside it.

The copy holds the files git would ship (``git ls-files --cached --others --exclude-standard`` of the
checkout, less whatever the pipeline itself writes), is its own git repository with one commit (so
``dvc exp`` works), uses the checkout's ``.venv`` (first on PATH; no environment is created), and
has its ``params.yaml`` composed with ``experiment=smoke`` (tiny budgets).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from itertools import takewhile
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]

#: The stages ``Project.repro`` reproduces: the data stages (``reference`` names the foreach group,
#: so ``dvc repro reference`` runs ingest -> fuse -> reference of every subject). Set to ``()`` (the
#: whole pipeline) once train/evaluate run with the smoke budgets of conf/experiment/smoke.yaml.
REPRO_TARGETS: tuple[str, ...] = ()

#: Hydra overrides every copy's params.yaml is composed with (and `dvc exp run` must repeat).
OVERRIDES: tuple[str, ...] = ("experiment=smoke",)

DATA_STAGES = ("ingest", "fuse", "reference")
_RUNNING = re.compile(r"^Running stage '([^']+)'", re.MULTILINE)
_SKIPPED = re.compile(r"^Stage '([^']+)' didn't change, skipping", re.MULTILINE)
_GIT_IDENTITY = {
    "GIT_AUTHOR_NAME": "pipeline tests",
    "GIT_AUTHOR_EMAIL": "tests@example.invalid",
    "GIT_COMMITTER_NAME": "pipeline tests",
    "GIT_COMMITTER_EMAIL": "tests@example.invalid",
}


def venv_bin() -> Path:
    """The checkout's ``.venv/bin`` (``make`` creates it), else the running interpreter's."""
    candidate = ROOT / ".venv" / "bin"
    return candidate if (candidate / "python").exists() else Path(sys.executable).parent


@dataclass(frozen=True)
class Result:
    """A finished command: its arguments, exit status, stdout and stderr interleaved, wall time (s)."""

    args: tuple[str, ...]
    returncode: int
    output: str
    seconds: float

    @property
    def ran(self) -> set[str]:
        """Stages DVC ran ("Running stage 'ingest@virtual_01'")."""
        return set(_RUNNING.findall(self.output))

    @property
    def skipped(self) -> set[str]:
        """Stages DVC found unchanged ("Stage 'ingest@virtual_01' didn't change, skipping")."""
        return set(_SKIPPED.findall(self.output))

    def __str__(self) -> str:
        return f"$ {' '.join(self.args)}  -> exit {self.returncode} in {self.seconds:.1f} s\n{self.output}"


def data_stages(stages: set[str]) -> set[str]:
    """The ingest/fuse/reference instances among ``stages``."""
    return {s for s in stages if s.split("@")[0] in DATA_STAGES}


def stages_of(subject: str) -> set[str]:
    return {f"{stage}@{subject}" for stage in DATA_STAGES}


@dataclass
class Project:
    """A copy of the project in a temporary directory, and commands run inside it."""

    root: Path
    env: dict[str, str] = field(repr=False)
    targets: tuple[str, ...] = REPRO_TARGETS

    @property
    def full_pipeline(self) -> bool:
        return not self.targets

    def run(self, *args: str | Path, check: bool = True, timeout: float = 900) -> Result:
        argv = tuple(str(a) for a in args)
        start = time.perf_counter()
        env = {**self.env, "PYTHONPATH": str(self.root)}  # the copy's own `pipeline` package
        proc = subprocess.run(argv, cwd=self.root, env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, timeout=timeout)  # fmt: skip
        result = Result(argv, proc.returncode, proc.stdout, time.perf_counter() - start)
        if check and result.returncode != 0:
            pytest.fail(f"command failed in {self.root}:\n{result}", pytrace=False)
        return result

    def dvc(self, *args: str | Path, check: bool = True) -> Result:
        return self.run("dvc", *args, check=check)

    def repro(self, *options: str, check: bool = True) -> Result:
        """``dvc repro [options] <REPRO_TARGETS>``."""
        return self.dvc("repro", *options, *self.targets, check=check)

    def git(self, *args: str) -> Result:
        return self.run("git", *args)

    def commit(self, message: str) -> None:
        self.git("add", "-A")
        self.git("commit", "-q", "--allow-empty", "-m", message)

    def compose(self, *overrides: str) -> Result:
        """Rewrite params.yaml from conf/ (``python -m pipeline.config``) with OVERRIDES + ``overrides``."""
        return self.run("python", "-m", "pipeline.config", *OVERRIDES, *overrides)

    def params(self) -> dict:
        return yaml.safe_load((self.root / "params.yaml").read_text())

    def set_param(self, dotted: str, value: object) -> None:
        """Change one value of params.yaml in place (what ``dvc repro`` reads)."""
        params = self.params()
        *parents, key = dotted.split(".")
        node = params
        for part in parents:
            node = node[part]
        assert key in node, f"params.yaml has no key {dotted}"
        node[key] = value
        (self.root / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))

    def set_subjects(self, subjects: list[str]) -> None:
        """List ``subjects`` in conf/data/default.yaml and recompose params.yaml, as a user would."""
        path = self.root / "conf" / "data" / "default.yaml"
        text, n = re.subn(r"^subjects:.*$", f"subjects: [{', '.join(subjects)}]", path.read_text(), flags=re.M)
        assert n == 1, f"{path}: no 'subjects:' line to edit"
        path.write_text(text)
        self.compose()
        assert self.params()["data"]["subjects"] == subjects

    def copy(self, dest: Path) -> Project:
        """An independent copy of this project (git repository, DVC cache and outputs included)."""
        shutil.copytree(self.root, dest, symlinks=True)
        return Project(dest, self.env, self.targets)


def pipeline_outputs(dvc_yaml: Path) -> list[str]:
    """Paths the pipeline writes (outs/metrics/plots of dvc.yaml), cut before the first templated
    component: ``processed/imu/${item}.parquet`` -> ``processed/imu``."""
    stages = (yaml.safe_load(dvc_yaml.read_text()) or {}).get("stages", {})
    paths = []
    for stage in stages.values():
        body = stage.get("do", stage)
        for kind in ("outs", "metrics", "plots"):
            for entry in body.get(kind, []) or []:
                path = next(iter(entry)) if isinstance(entry, dict) else entry
                fixed = list(takewhile(lambda part: "${" not in part, Path(path).parts))
                if fixed:
                    paths.append("/".join(fixed))
    return paths


def shipped_files(root: Path) -> list[str]:
    """Files a clean clone of ``root`` has: tracked or not ignored, less the pipeline's outputs."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=root, check=True, capture_output=True, text=True).stdout  # fmt: skip
    generated = pipeline_outputs(root / "dvc.yaml")
    files = []
    for name in filter(None, listed.split("\0")):
        if any(name == g or name.startswith(g + "/") for g in generated):
            continue
        if (root / name).is_file():  # a tracked file deleted in the checkout is not shipped
            files.append(name)
    return files


def subprocess_env(site_cache: Path) -> dict[str, str]:
    """The environment of commands in a copy: the checkout's venv first on PATH, one thread, no
    DVC analytics, DVC's site cache under the tests' temporary directory, a git identity."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("DVC_", "GIT_", "VIRTUAL_ENV"))}
    env.update(_GIT_IDENTITY)
    env.update(
        PATH=f"{venv_bin()}{os.pathsep}{env.get('PATH', '')}",
        PYTHONUNBUFFERED="1",
        OMP_NUM_THREADS="1",
        MKL_NUM_THREADS="1",
        DVC_NO_ANALYTICS="1",
        DVC_SITE_CACHE_DIR=str(site_cache),
    )
    return env
