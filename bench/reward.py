"""Does the reward pay for suppression? The baselines' reward per case, and what the actuator layout allows.

Run: ``python -m bench.reward [OVERRIDE ...]`` (``make bench-reward``), with Hydra overrides of
``conf/`` (e.g. ``experiment=study`` or ``sim.env.slow_torque_hz=0.1``; none: params.yaml). Prints,
for each case (default: the four single axes), on the test ranges, one episode per recording and
seed (paired: every controller meets the same episodes):

- the mean reward per step of ``none`` (0 with the default drift term), ``oracle``, ``classical``
  and ``predictive`` (the classical controller's predictor on the paper observation): a reward
  under which zero force scores as well as the oracle cannot teach a policy to suppress tremor,
  whatever the agent or budget;
- the frontier of the layout between suppression and voluntary deviation: the oracle with the
  drift-aware allocation (``OracleController(drift_weight=β)``) at growing β, each as the median
  tremor-band power removed (%) and voluntary deviation (deg) with the evaluation's estimators
  (``pipeline.evaluate.episode``), beside the classical and predictive controllers', and predictive
  with the same slow-torque balance (``PredictiveController(drift_weight=β)``, from its observation).

References: ``processed/reference/*.parquet`` (``dvc repro reference``), else the synthetic fixture.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bench.env import _references  # noqa: E402
from pipeline.config import compose, load_params  # noqa: E402
from pipeline.evaluate.config import EvaluateConfig  # noqa: E402
from pipeline.evaluate.episode import episode_metrics  # noqa: E402
from pipeline.evaluate.rollout import make_env, run_round  # noqa: E402
from pipeline.evaluate.run import sim_for  # noqa: E402
from pipeline.sim.env_config import sim_parts  # noqa: E402
from pipeline.sim.baselines import make_controller  # noqa: E402

SINGLE_AXES = ("SFE", "SAA", "SEIR", "EFE")
DRIFT_WEIGHTS = (0.0, 0.1, 0.3, 1.0, 3.0)
PREDICTIVE_DRIFT_WEIGHTS = (0.003, 0.01, 0.03, 0.1)  # predictive's own slow-torque balance (no privileges)


def reward_per_step(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int, **kw) -> float:
    """Mean reward per step of controller ``name`` over ``seeds`` rounds of one episode per recording."""
    env = make_env(refs, sim, case, cfg)
    ctrl = make_controller(name, env, **kw)
    total, steps = 0.0, 0
    for s in range(seeds):
        obs, _ = env.reset(seed=cfg.seed + s)
        ctrl.reset(env.num_envs, cfg.seed + s)
        done = np.zeros(env.num_envs, dtype=bool)
        while not done.all():
            obs, reward, terminated, truncated, _ = env.step(ctrl.act(obs, env))
            total += float(reward[~done].sum())
            steps += int((~done).sum())
            done |= terminated | truncated
    return total / steps


def episode_rows(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int, **kw) -> list[dict]:
    """The evaluation's metrics of every episode of controller ``name``: ``seeds`` rounds of one per recording."""
    env = make_env(refs, sim, case, cfg)
    ctrl = make_controller(name, env, **kw)
    return [episode_metrics(ep, cfg) for s in range(seeds)
            for ep in run_round(env, ctrl, cfg.seed + s, name, case, s, refs)]


def power_and_deviation(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int, **kw) -> tuple[float, float]:
    """Median tremor-band power removed (%, mean over the case's axes) and voluntary deviation (deg)."""
    rows = episode_rows(refs, sim, case, name, cfg, seeds, **kw)
    return (float(np.median([r["power_reduction_pct"] for r in rows])),
            float(np.median([r["voluntary_deviation_deg"] for r in rows])))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/ (none: params.yaml)")
    parser.add_argument("--cases", nargs="+", default=list(SINGLE_AXES))
    parser.add_argument("--seeds", type=int, default=2, help="episodes per recording")
    parser.add_argument("--drift-weights", nargs="+", type=float, default=list(DRIFT_WEIGHTS),
                        help="the oracle's drift weights beta on the frontier")
    args = parser.parse_args()
    refs, source = _references()
    params = compose(args.overrides) if args.overrides else load_params()
    sim, cfg = sim_parts(params["sim"]), EvaluateConfig()  # parsed once; sim_for gives each controller its env
    rw = params["sim"]["env"]["reward"]
    print(f"references: {len(refs)} recordings from {source}; test ranges, {args.seeds} x {len(refs)} episodes per case")
    print(f"reward: slow_torque_hz {params['sim']['env']['slow_torque_hz']}, " + ", ".join(f"{k} {v}" for k, v in rw.items()))
    print("mean reward per step (where zero force earns as much as the oracle, suppression cannot be learnt)")
    for case in args.cases:
        r = {name: reward_per_step(refs, sim_for(name, sim), case, name, cfg, args.seeds)
             for name in ("none", "oracle", "classical", "predictive")}
        verdict = "pays" if r["oracle"] > r["none"] else "does NOT pay"
        print(f"  {case:16s} none {r['none']:+.3f}   oracle {r['oracle']:+.3f}   classical {r['classical']:+.3f}   "
              f"predictive {r['predictive']:+.3f}   suppression {verdict}")
    print("frontier: median power removed (%) / voluntary deviation (deg); oracle at drift weight beta, classical, "
          "predictive, predictive at drift weight beta")
    points = ([("oracle", f"b={beta:g}", {"drift_weight": beta}) for beta in args.drift_weights]
              + [(name, f"  {name}", {}) for name in ("classical", "predictive")]
              + [("predictive", f"b={beta:g}", {"drift_weight": beta}) for beta in PREDICTIVE_DRIFT_WEIGHTS])
    for case in args.cases:
        cells = []
        for name, label, kw in points:
            p, d = power_and_deviation(refs, sim_for(name, sim), case, name, cfg, args.seeds, **kw)
            cells.append(f"{label} {p:5.1f}/{d:4.2f}")
        print(f"  {case:16s} " + "  ".join(cells))
    p_none = {case: power_and_deviation(refs, sim_for("none", sim), case, "none", cfg, args.seeds)[1]
              for case in args.cases}
    print("voluntary deviation without the exoskeleton (deg): "
          + ", ".join(f"{case} {d:.2f}" for case, d in p_none.items()))


if __name__ == "__main__":
    main()
