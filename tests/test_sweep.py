"""``python -m pipeline.sweep -m``: sweeps through the joblib and Ray launchers (slow); the SLURM config composes.

Each sweep runs in a fresh project directory holding only ``processed/reference/`` (fixture
trajectories), with ``experiment=tiny`` budgets; jobs run as real subprocesses, bounded in time.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pipeline.config import compose
from pipeline.sim.references import make_reference_parquet
from pipeline.sweep import case_score, job_params

SUBJECT = "virtual_01"  # data.subjects' default, so no override is needed
SWEEP_TIMEOUT_S = 240


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("sweep_project")
    make_reference_parquet(root / "processed" / "reference", SUBJECT, ("shoulder_flexion", "elbow_flexion"),
                           takes=1, n_steps=96)
    return root


def _env(**extra: str) -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "1", **extra}


TWO_SEEDS = ("cases=[EFE]", "train.seeds=[0],[1]")


def sweep(project: Path, out: Path, *overrides: str, env: dict[str, str] | None = None,
          jobs: tuple[str, ...] = TWO_SEEDS) -> str:
    """Run a tiny sweep (default: two seeds as two jobs) from ``project`` into ``out``; returns its output."""
    cmd = [sys.executable, "-m", "pipeline.sweep", "-m", "experiment=tiny", *jobs, f"hydra.sweep.dir={out}", *overrides]
    proc = subprocess.run(["nice", *cmd], cwd=project, env=env or _env(), capture_output=True, text=True,
                          timeout=SWEEP_TIMEOUT_S)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output[-4000:]
    return output


def assert_two_jobs(project: Path, out: Path) -> list[dict]:
    """Both jobs wrote their outputs; distinct seeds trained distinct controllers, met the same baselines."""
    results = []
    for job, seed in ((0, 0), (1, 1)):
        d = out / str(job)
        for rel in (f"models/EFE/seed_{seed}/controller.pt", f"models/EFE/seed_{seed}/config.yaml",
                    "dvclive/EFE.json", "metrics/EFE.json", "evaluation/EFE/episodes.csv",
                    "plots/EFE/td7.csv", "params.yaml", "sweep_result.json"):
            assert (d / rel).is_file(), f"job {job}: {rel} missing"
        result = json.loads((d / "sweep_result.json").read_text())
        metrics = json.loads((d / "metrics" / "EFE.json").read_text())
        assert result["seeds"] == [seed]
        assert result["score"] == pytest.approx(metrics["td7"]["red"])
        results.append(result)
    heads = [r["cases"]["EFE"]["headline"] for r in results]
    assert results[0]["score"] != results[1]["score"]
    for ctrl in ("oracle", "classical"):  # evaluation seeds do not follow the training seed
        assert heads[0][ctrl] == heads[1][ctrl]
    for name in ("models", "metrics", "checkpoints", "dvclive"):  # nothing leaks into the project
        assert not (project / name).exists()
    return results


@pytest.mark.slow
@pytest.mark.training
def test_joblib_sweep_runs_two_jobs_in_parallel(project, tmp_path):
    out = tmp_path / "local"
    output = sweep(project, out, "hydra/launcher=local")
    assert "n_jobs=2" in output and "is launching 2 jobs" in output
    assert_two_jobs(project, out)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_head(tmp_path):
    """A one-node Ray instance (2 CPUs, token authentication) in its own process group; always stopped."""
    ray = Path(sys.executable).with_name("ray")
    if not ray.exists():
        pytest.skip("ray is not installed in this environment")
    token = tmp_path / "ray_token"
    token.write_text(secrets.token_hex(32))
    temp_dir = Path(f"/tmp/ray-test-{secrets.token_hex(4)}")  # short: Ray's socket paths must fit 107 bytes
    # RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0: Ray keeps its daemons on 127.0.0.1 instead of swapping in
    # the host's address, so all traffic stays on loopback.
    env = _env(RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0", RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
    port = _free_port()
    cmd = ["nice", str(ray), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=2",
           "--include-dashboard=false", f"--dashboard-port={_free_port()}",
           f"--ray-client-server-port={_free_port()}", "--object-store-memory=100000000",
           f"--temp-dir={temp_dir}", "--disable-usage-stats"]
    # own session: every Ray daemon shares the group of `ray start`, so teardown ends exactly those
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, output[-3000:]
        yield f"127.0.0.1:{port}", env
    finally:
        _stop_group(proc.pid)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _stop_group(pgid: int, grace_s: float = 5.0) -> None:
    """SIGTERM the process group, then SIGKILL what is left after ``grace_s``."""
    try:
        os.killpg(pgid, signal.SIGTERM)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.5)
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        pass


@pytest.mark.slow
@pytest.mark.training
def test_ray_sweep_on_a_local_ray_instance(project, tmp_path, ray_head):
    address, env = ray_head
    out = tmp_path / "ray"
    output = sweep(project, out, "hydra/launcher=ray", f"hydra.launcher.ray.init.address={address}", env=env)
    assert "Ray Launcher is launching 2 jobs" in output and "Connecting to existing Ray cluster" in output
    assert_two_jobs(project, out)


@pytest.mark.slow
@pytest.mark.training
def test_study_on_a_local_ray_instance_one_job_per_case_and_mode_collected_into_the_report(project, tmp_path, ray_head):
    """The study beyond one machine: one Ray job per case (its seed batch) and observation mode, the
    jobs' evaluations collected into the report's study section."""
    address, env = ray_head
    out = tmp_path / "ray_study"
    output = sweep(project, out, "hydra/launcher=ray", f"hydra.launcher.ray.init.address={address}", env=env,
                   jobs=("cases=[SFE],[EFE]", "sim.env.observation.mode=paper,sensor", "train.seeds=[0,1]"))
    assert "Ray Launcher is launching 4 jobs" in output
    report_params = tmp_path / "params.yaml"
    report_params.write_text(yaml.safe_dump(compose(["experiment=tiny", "cases=[]"])))
    root = tmp_path / "report_root"
    root.mkdir()
    proc = subprocess.run([sys.executable, "-m", "pipeline.stages.report", "--params", str(report_params),
                           "--root", str(root), "--study-sweep", str(out)], env=env, capture_output=True, text=True,
                          timeout=SWEEP_TIMEOUT_S)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    text = (root / "reports" / "report.md").read_text()
    for case in ("SFE", "EFE"):
        for obs in ("paper", "sensor"):
            assert f"| {case} | TD7, {obs} observation |" in text
            assert f"| {case} | {obs} |" in text  # the figures-to-reach row
    assert (root / "reports" / "study_suppression.png").is_file()


def test_slurm_launcher_config_composes_into_a_valid_sbatch_script(tmp_path):
    """Without a cluster: the composed launcher config, mapped to submitit's parameters as the plugin
    maps them, is accepted by submitit and renders the documented resources into the sbatch script."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import get_class
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
    from omegaconf import OmegaConf
    from submitit.slurm.slurm import SlurmExecutor, _make_sbatch_string

    from pipeline.config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
        cfg = compose("config", overrides=["hydra/launcher=slurm", f"hydra.sweep.dir={tmp_path}"],
                      return_hydra_config=True)
    launcher = OmegaConf.to_container(cfg.hydra.launcher, resolve=False)
    assert get_class(launcher.pop("_target_")).__name__ == "SlurmLauncher"
    for key in ("partition", "timeout_min", "cpus_per_task", "gpus_per_node", "mem_gb", "array_parallelism", "setup"):
        assert launcher.get(key) is not None, key
    for key in ("submitit_folder", "max_num_timeout"):  # executor init keys, not sbatch parameters
        launcher.pop(key)
    launcher["name"] = "sweep"
    generic = set(OmegaConf.structured(BaseQueueConf).keys())
    renamed = SlurmExecutor._equivalence_dict()
    params = {renamed.get(k, k) if k in generic else k: v for k, v in launcher.items()}
    unknown = set(params) - SlurmExecutor._valid_parameters()
    assert not unknown, f"not submitit SLURM parameters: {unknown}"
    params["mem"] = f"{params['mem']}GB"
    script = _make_sbatch_string(command="python -m pipeline.sweep", folder=str(tmp_path), **params)
    for line in (f"#SBATCH --partition={cfg.hydra.launcher.partition}",
                 f"#SBATCH --time={cfg.hydra.launcher.timeout_min}",
                 f"#SBATCH --cpus-per-task={cfg.hydra.launcher.cpus_per_task}",
                 f"#SBATCH --gpus-per-node={cfg.hydra.launcher.gpus_per_node}",
                 f"#SBATCH --mem={cfg.hydra.launcher.mem_gb}GB", "export OMP_NUM_THREADS=1"):
        assert line in script, line


def test_score_is_the_controllers_headline_power_reduction():
    metrics = {"case": "SAA-EFE", "headline": {"td7": {"red": 60.0, "dev": 0.8}, "oracle": {"red": 95.0}}}
    assert case_score(metrics) == 60.0
    assert case_score(metrics, "oracle") == 95.0
    assert case_score({"case": "EFE", "headline": {"oracle": {"red": 90.0}}}) is None  # td7 not evaluated
    assert case_score({"case": "EFE", "headline": {"td7": {"red": None}}}) is None  # no finite figure


def test_job_params_make_the_reference_dir_absolute_and_drop_hydra(tmp_path):
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({"hydra": {"x": 1}, "seed": 3, "train": {"reference_dir": "processed/reference"}})
    params = job_params(cfg, tmp_path)
    assert params == {"seed": 3, "train": {"reference_dir": str(tmp_path.resolve() / "processed" / "reference")}}
    cfg.train.reference_dir = "/data/ref"
    assert job_params(cfg, tmp_path)["train"]["reference_dir"] == "/data/ref"
