"""Benchmark of the training stage: environment steps/s of a whole training run, the wall time of
the default budget, the exported controller's latency on one core, and its tremor suppression.

    python -m bench.training [--steps N] [--case EFE] [--episodes 16] [--params params.yaml]

Trains ``case`` with the ``train``/``agent``/``sim`` sections of params.yaml (the default budget
unless ``--steps`` shortens it: the default-budget time is then extrapolated from the measured
rate after the random warm-up), on ``processed/reference/<subject>.parquet`` when present, else
on the synthetic reference fixture (4 movements × 2 takes). Then: one control step of the exported
controller.pt (one observation, ``torch.set_num_threads(1)``), and a quick assessment on held-out
episodes (test randomisation ranges) of the trained controller beside the none and oracle
baselines. Timings on a shared machine are noisy: run it on a quiet one for figures to quote.
"""

from __future__ import annotations

import argparse
import copy
import logging
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from pipeline.config import PARAMS_FILE, load_params, section, typed
from pipeline.sim.baselines import make_controller
from pipeline.sim.references import load_references, make_reference_parquet
from pipeline.train.assess import ScriptedPolicy, assess, summary
from pipeline.train.config import TrainConfig
from pipeline.train.export import CONTROLLER_FILE, write_model_dir
from pipeline.train.run import reference_files, train


def references(params: dict, tmp: Path) -> tuple[list, str]:
    cfg = typed(TrainConfig, section(params, "train"))
    files = reference_files(cfg, params)
    if all(f.exists() for f in files):
        return load_references(files), ", ".join(map(str, files))
    return load_references(make_reference_parquet(tmp)), "synthetic fixture (processed/reference absent)"


def latency_ms(module: torch.jit.ScriptModule, obs_dim: int, n: int = 2000) -> tuple[float, float]:
    """Median and 99th-percentile wall time of one call on one observation, ms."""
    torch.set_num_threads(1)
    x = torch.zeros(obs_dim)
    with torch.no_grad():
        for _ in range(50):
            module(x)
        times = np.empty(n)
        for i in range(n):
            t = time.perf_counter()
            module(x)
            times[i] = time.perf_counter() - t
    return 1e3 * float(np.median(times)), 1e3 * float(np.percentile(times, 99))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--case", default="EFE")
    p.add_argument("--steps", type=int, default=None, help="shorter run (default: the configured budget)")
    p.add_argument("--episodes", type=int, default=16, help="held-out episodes for the assessment (0: skip)")
    p.add_argument("--override", nargs="*", default=[], help="section.key=value (yaml value), e.g. agent.lr=1e-3")
    args = p.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s", datefmt="%H:%M:%S")

    import yaml

    params = copy.deepcopy(load_params(args.params))
    for item in args.override:
        key, value = item.split("=", 1)
        node = params
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    budget = int(params["train"].get("steps", TrainConfig.steps))
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        refs, source = references(params, tmp)
        print(f"references: {len(refs)} recordings from {source}")
        out = train(args.case, params, refs, live_dir=None, progress=True, stop_after=args.steps)
        rate = out.env_steps / out.wall_s
        print(f"training: {out.env_steps} environment steps, {out.training_steps} gradient updates in {out.wall_s:.1f} s "
              f"= {rate:.0f} env steps/s, {out.training_steps / out.wall_s:.0f} updates/s; CPU time {out.cpu_s:.1f} s "
              f"({out.setup.cfg.threads} thread(s), {out.setup.device})")
        if out.env_steps < budget:
            steady = out.history[-1].get("train/steps_per_s", rate) if out.history else rate
            total = out.wall_s + (budget - out.env_steps) / steady
            print(f"default budget ({budget} steps): ≈ {total / 60:.1f} min (extrapolated at the last window's "
                  f"{steady:.0f} steps/s)")
        else:
            print(f"default budget ({budget} steps): {out.wall_s / 60:.1f} min")
        model = write_model_dir(tmp / "model", out.setup.agent, out.setup.env, {"case": args.case})
        module = torch.jit.load(str(model / CONTROLLER_FILE))
        med, p99 = latency_ms(module, out.setup.spec["obs_dim"])
        print(f"controller.pt latency, one control step on 1 core: median {med:.3f} ms, p99 {p99:.3f} ms (budget 25 ms at 40 Hz)")
        if args.episodes:
            env_f_max = out.setup.env.unwrapped.f_max
            sim = params.get("sim", {})
            for name, ctrl in (("td7", ScriptedPolicy(module, env_f_max)), ("none", make_controller("none")),
                               ("oracle", make_controller("oracle"))):
                res = assess(ctrl, refs, sim, args.case, episodes=args.episodes)
                print(f"held-out ({args.episodes} episodes, test ranges) {name:7s}: {summary(res)}")


if __name__ == "__main__":
    main()
