"""How the allocation weighs the tremor axes: the baselines on the cases with several axes at each axis balance.

Run: ``python -m bench.allocation [OVERRIDE ...]`` (``make bench-allocation``), with Hydra overrides of
``conf/`` (none: params.yaml). Every allocation (the oracle's, classical's, predictive's, the residual
base's, the torque actions') weighs tremor axis i's squared residual torque by (τ_ref/τ_max,i)^(2γ),
γ = ``sim.env.axis_balance``: at 0 in N·m, so SFE's tremor (10 N·m peak) outweighs SEIR's (2.5 N·m)
sixteen times; at 1 each axis against its own tremor. Prints, per case with several axes (or
``--cases``), controller and γ (``--balances``), on the test ranges (one episode per recording and
seed, paired), the median tremor-band power removed (%) per tremor axis and its mean over the axes,
and the voluntary deviation (deg), with the evaluation's estimators. A single axis's weight is 1
whatever γ, so the single-axis cases do not change.

References: ``processed/reference/*.parquet`` (``dvc repro reference``), else the synthetic fixture.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench.env import _references  # noqa: E402
from pipeline.config import compose, load_params  # noqa: E402
from pipeline.evaluate.config import EvaluateConfig, evaluation_params  # noqa: E402
from pipeline.evaluate.episode import episode_metrics  # noqa: E402
from pipeline.evaluate.rollout import make_env, run_round  # noqa: E402
from pipeline.evaluate.run import sim_for  # noqa: E402
from pipeline.sim.baselines import make_controller  # noqa: E402
from pipeline.study.config import all_cases  # noqa: E402

BALANCES = (0.0, 0.5, 1.0)
CONTROLLERS = ("oracle", "predictive", "classical")


def episode_rows(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int) -> list[dict]:
    """The evaluation's metrics of every episode of baseline ``name``: ``seeds`` rounds of one per recording."""
    env = make_env(refs, sim, case, cfg)
    ctrl = make_controller(name, env)
    return [episode_metrics(ep, cfg) for s in range(seeds)
            for ep in run_round(env, ctrl, cfg.seed + s, name, case, s, refs)]


def per_axis(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int) -> tuple[dict[str, float], float]:
    """Median power removed (%) per tremor axis of ``case`` and ``mean``, and the median deviation (deg)."""
    rows = episode_rows(refs, sim, case, name, cfg, seeds)
    power = {axis: float(np.median([r[f"power_reduction_pct_{axis}"] for r in rows])) for axis in case.split("-")}
    power["mean"] = float(np.median([r["power_reduction_pct"] for r in rows]))
    return power, float(np.median([r["voluntary_deviation_deg"] for r in rows]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/ (none: params.yaml)")
    parser.add_argument("--cases", nargs="+", default=[c for c in all_cases() if "-" in c])
    parser.add_argument("--balances", nargs="+", type=float, default=list(BALANCES))
    parser.add_argument("--seeds", type=int, default=2, help="episodes per recording")
    args = parser.parse_args()
    refs, source = _references()
    params = compose(args.overrides) if args.overrides else load_params()
    parsed = evaluation_params(params)
    sim, cfg = parsed.sim, parsed.evaluate
    print(f"references: {len(refs)} recordings from {source}; test ranges, {args.seeds} x {len(refs)} episodes per case")
    print("median power removed (%): mean over the axes (per axis) / voluntary deviation (deg), at axis balance g")
    for case in args.cases:
        for name in CONTROLLERS:
            cells = []
            for balance in args.balances:
                balanced = dataclasses.replace(sim, env=dataclasses.replace(sim.env, axis_balance=balance))
                power, dev = per_axis(refs, sim_for(name, balanced), case, name, cfg, args.seeds)
                axes = " ".join(f"{axis} {power[axis]:.1f}" for axis in case.split("-"))
                cells.append(f"g={balance:g} {power['mean']:5.1f} ({axes}) / {dev:.2f}")
            print(f"  {case:16s} {name:10s} " + "   ".join(cells), flush=True)


if __name__ == "__main__":
    main()
