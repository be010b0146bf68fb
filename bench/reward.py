"""The reward audit: does the reward the agent trains on rank controllers as the evaluation does, on every case?

Run: ``python -m bench.reward [OVERRIDE ...]`` (``make bench-reward``), with Hydra overrides of
``conf/`` (e.g. ``sim.env.reward.form=paper``; none: params.yaml). For each case (default: all 15,
or ``--cases``), on the test ranges, ``--seeds`` rounds of one episode per reference recording of
``train.subjects`` (the evaluation's episodes, paired: every controller meets the same ones), it
runs the baselines and points along the layout's frontier between suppression and deviation:

- ``none``, ``oracle``, ``classical``, ``predictive`` (the evaluation's baselines);
- the oracle with the slow-torque balance β (``oracle b=β``: less drift, less suppression), the
  oracle's and classical's forces scaled by s (``oracle x s``: a weaker cancellation), and predictive
  with β = 0.03;

and prints, per controller, the mean reward per step and the evaluation's figures on the same
episodes (median tremor-band power removed, %, mean over the case's axes, and median voluntary
deviation, deg, ``pipeline.evaluate.episode``). Then two checks:

- rank: oracle > classical > none in mean reward (a reward under which zero force scores as well as
  the oracle cannot teach suppression, whatever the agent or budget);
- order: of two controllers, the one that removes more tremor-band power (by more than
  ``--margin`` points) with no more voluntary deviation earns more; each pair that breaks it is listed.

The reward does not depend on the observation mode (it is the simulator's, from the arm's true state):
classical runs with the sensor observation and predictive with the paper one, the others with either,
on the same episodes. References: ``processed/reference`` (``dvc repro reference``), else the synthetic fixture.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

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

#: (label, baseline, its keyword arguments, force scale s or None): the audited controllers.
POINTS: tuple[tuple[str, str, dict[str, float], float | None], ...] = (
    ("none", "none", {}, None),
    ("oracle", "oracle", {}, None),
    ("classical", "classical", {}, None),
    ("predictive", "predictive", {}, None),
    ("oracle b=0.1", "oracle", {"drift_weight": 0.1}, None),
    ("oracle b=0.3", "oracle", {"drift_weight": 0.3}, None),
    ("oracle x0.8", "oracle", {}, 0.8),
    ("oracle x0.5", "oracle", {}, 0.5),
    ("classical x0.5", "classical", {}, 0.5),
    ("predictive b=0.03", "predictive", {"drift_weight": 0.03}, None),
)


class Scaled:
    """A controller whose cable forces are ``scale`` times another's (a weaker cancellation)."""

    def __init__(self, inner: Any, scale: float):
        self.inner, self.scale = inner, scale

    def reset(self, num_envs: int, seed: int | None = None) -> None:
        self.inner.reset(num_envs, seed)

    def act(self, obs: np.ndarray, env: Any) -> np.ndarray:
        return (np.asarray(self.inner.act(obs, env)) + 1.0) * self.scale - 1.0


class RewardTap:
    """The environment, recording every step's reward [N] (everything else passes through)."""

    def __init__(self, env: Any):
        self.env, self.rewards = env, []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, **kw: Any):
        self.rewards = []
        return self.env.reset(**kw)

    def step(self, actions: np.ndarray):
        out = self.env.step(actions)
        self.rewards.append(np.asarray(out[1], dtype=float))
        return out


def audit_point(refs, sim, case: str, name: str, cfg: EvaluateConfig, seeds: int, scale: float | None = None,
                **kw: Any) -> dict[str, float]:
    """Mean reward per step, median power removed (%) and median voluntary deviation (deg) of one
    controller on ``seeds`` rounds of one episode per recording."""
    env = RewardTap(make_env(refs, sim_for(name, sim), case, cfg))
    ctrl = make_controller(name, env.env, **kw)
    ctrl = Scaled(ctrl, scale) if scale is not None else ctrl
    total, steps, rows = 0.0, 0, []
    for s in range(seeds):
        episodes = run_round(env, ctrl, cfg.seed + s, name, case, s, refs)
        rewards = np.stack(env.rewards)  # [T, N]
        for i, ep in enumerate(episodes):
            total += float(rewards[: ep.steps, i].sum())
            steps += ep.steps
            rows.append(episode_metrics(ep, cfg))
    return {"reward": total / steps,
            "power": float(np.median([r["power_reduction_pct"] for r in rows])),
            "deviation": float(np.median([r["voluntary_deviation_deg"] for r in rows]))}


def order_violations(points: dict[str, dict[str, float]], margin: float) -> list[str]:
    """Pairs ``a>b`` where a removes more than ``margin`` points more power than b with no more
    deviation, yet earns no more reward."""
    return [f"{a} > {b}" for a, pa in points.items() for b, pb in points.items()
            if a != b and pa["power"] > pb["power"] + margin and pa["deviation"] <= pb["deviation"]
            and pa["reward"] <= pb["reward"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of conf/ (none: params.yaml)")
    parser.add_argument("--cases", nargs="+", default=None, help="tremor cases (default: all 15)")
    parser.add_argument("--seeds", type=int, default=2, help="episodes per recording")
    parser.add_argument("--margin", type=float, default=1.0, help="points of power removed that count as more")
    args = parser.parse_args()
    params = compose(args.overrides) if args.overrides else load_params()
    refs, source = _references(params)
    parsed = evaluation_params(params)
    sim, cfg = parsed.sim, parsed.evaluate  # parsed once; sim_for gives each controller its env
    reward = params["sim"]["env"]["reward"]
    form = reward["form"]
    cases = args.cases or all_cases()
    print(f"references: {len(refs)} recordings from {source}; test ranges, {args.seeds} x {len(refs)} episodes per case")
    print(f"reward form {form}: " + ", ".join(f"{k} {v}" for k, v in reward[form].items()))
    print("per controller: mean reward per step | median power removed % / median voluntary deviation deg")
    failures = 0
    for case in cases:
        points = {label: audit_point(refs, sim, case, name, cfg, args.seeds, scale, **kw)
                  for label, name, kw, scale in POINTS}
        rank = points["oracle"]["reward"] > points["classical"]["reward"] > points["none"]["reward"]
        broken = order_violations(points, args.margin)
        failures += (not rank) + len(broken)
        print(f"  {case:16s} rank oracle > classical > none: {'yes' if rank else 'NO'}; "
              f"order broken by: {', '.join(broken) if broken else 'none'}")
        print("    " + "  ".join(f"{label} {p['reward']:+.3f} | {p['power']:5.1f}/{p['deviation']:4.2f}"
                                  for label, p in points.items()))
    print(f"{len(cases)} cases: {failures} failed check(s)")


if __name__ == "__main__":
    main()
