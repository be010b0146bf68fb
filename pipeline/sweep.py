"""Hydra multirun sweeps: each job trains and evaluates every case of ``cases`` in its own directory.

    python -m pipeline.sweep -m hydra/launcher=local experiment=tiny 'train.seeds=[0],[1]'
    python -m pipeline.sweep -m hydra/launcher=slurm train.steps=120000,240000
    python -m pipeline.sweep -m hydra/launcher=ray hydra.launcher.ray.init.address=HOST:6379 'cases=[SFE],[EFE]'

A job gets the composed config (the tree of params.yaml) and writes into its Hydra output directory
``<sweep dir>/<job number>/``: ``params.yaml`` (what it ran, usable with the stages' ``--params``),
``models/<case>/``, ``checkpoints/<case>/`` (a requeued job resumes), ``dvclive/<case>/``,
``metrics/<case>.json`` (headline), ``evaluation/<case>/`` (``summary.json``: everything), ``plots/<case>/`` and ``sweep_result.json``.
References are read from ``<project>/<train.reference_dir>`` by absolute path (project = the
directory the sweep was started from; an absolute ``train.reference_dir`` is used as it is), so a job
works whether or not Hydra changes directory, and in Ray or SLURM workers on a shared filesystem.

The job returns its score for sweepers (higher is better): the trained controller's tremor-band
power reduction (%, mean over the case's tremor axes; IQM over seeds × episodes), averaged over the
cases.
Guide: docs/scale-out.md.
"""

from __future__ import annotations

import logging
import math
import statistics
from pathlib import Path
from typing import Any

import hydra
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from pipeline.config import CONF_DIR
from pipeline.evaluate.config import evaluation_params
from pipeline.evaluate.run import evaluate_case, jsonable, write_outputs
from pipeline.io import write_json, write_text
from pipeline.train.case import train_case

log = logging.getLogger(__name__)

RESULT_FILE = "sweep_result.json"


def case_score(metrics: dict[str, Any], controller: str = "td7") -> float | None:
    """``controller``'s headline tremor-band power reduction (%): the IQM over seeds × episodes of the
    mean over the case's tremor axes (``metrics["headline"][controller]["red"]``); None if absent."""
    red = (metrics.get("headline") or {}).get(controller, {}).get("red")
    return None if red is None or not math.isfinite(red) else float(red)


def job_params(cfg: DictConfig, project: Path) -> dict[str, Any]:
    """The job's params.yaml tree, with ``train.reference_dir`` made absolute (against ``project``)."""
    params: dict[str, Any] = OmegaConf.to_container(cfg, resolve=True)  # type: ignore[assignment]
    params.pop("hydra", None)
    ref_dir = Path(params["train"]["reference_dir"])
    params["train"]["reference_dir"] = str(ref_dir if ref_dir.is_absolute() else (project / ref_dir).resolve())
    return params


def run_job(params: dict[str, Any], out: Path, progress: bool = False) -> dict[str, Any]:
    """Train then evaluate every case of ``params['cases']`` into ``out``; writes and returns the result."""
    out.mkdir(parents=True, exist_ok=True)
    params_file = out / "params.yaml"
    write_text(yaml.safe_dump(params, sort_keys=False, default_flow_style=None, width=100), params_file)
    p = evaluation_params(params, params_file)  # typed once, for every case
    cases: dict[str, Any] = {}
    for case in params["cases"]:
        log.info("%s: training (seeds %s) into %s", case, p.train.seeds, out)
        # the training stage's own call (same resolved config.yaml as `dvc repro`), with this job's directories
        train_case(case, p, out / "models", out / "checkpoints", out / "dvclive", progress=progress)
        log.info("%s: evaluating", case)
        ev = evaluate_case(case, p, root=out, models_dir=out / "models", progress=progress)
        write_outputs(ev, out)
        metrics = jsonable(ev.metrics_json())
        cases[case] = {"score": case_score(metrics), "headline": metrics["headline"],
                       "summary": str(Path("evaluation") / case / "summary.json")}
        log.info("%s: score %s (td7 IQM of the tremor-band power reduction, %%, mean over axes)", case, cases[case]["score"])
    scores = [c["score"] for c in cases.values() if c["score"] is not None]
    result = {"seeds": list(p.train.seeds), "score": statistics.fmean(scores) if scores else None, "cases": cases}
    write_json(result, out / RESULT_FILE)
    return result


def job(cfg: DictConfig) -> float:
    """One sweep job (module docstring); returns its score (NaN when no case has one)."""
    hc = HydraConfig.get()
    out = Path(hc.runtime.output_dir)
    overrides = " ".join(hc.overrides.task) or "(no overrides)"
    log.info("job %s: %s -> %s", hc.job.get("num", 0), overrides, out)
    result = run_job(job_params(cfg, Path(hc.runtime.cwd)), out)
    log.info("job %s: score %s", hc.job.get("num", 0), result["score"])
    return float("nan") if result["score"] is None else float(result["score"])


#: The Hydra application. ``job`` stays a plain module attribute, so the launchers that pickle the
#: task (joblib's loky, Ray, submitit) ship a reference to ``pipeline.sweep.job``, not its code.
#: The config directory is given absolutely: under ``python -m`` Hydra would look for ``../conf``
#: as a Python package.
main = hydra.main(config_path=str(CONF_DIR), config_name="config", version_base=None)(job)


if __name__ == "__main__":
    from pipeline.sweep import main as _main  # the importable module's job, not __main__'s

    _main()
