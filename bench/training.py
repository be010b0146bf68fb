"""Benchmark of the training stage: environment steps/s of a whole training run, the wall time of
the default budget, the exported controller's latency on one core, and its tremor suppression.

    python -m bench.training [--steps N] [--case EFE] [--episodes 16] [--params params.yaml]
    python -m bench.training --compare --steps 12000 [--seeds 3] [--threads 1 2]

Trains the ``train.seeds`` of ``case`` together, as the stage does, with the ``train``/``agent``/
``sim`` sections of params.yaml (the default budget unless ``--steps`` shortens it: the
default-budget time is then extrapolated from the measured rate after the random warm-up), on
``processed/reference/<subject>.parquet`` when present, else on the synthetic reference fixture
(4 movements × 2 takes). Then: one control step of the first seed's exported controller.pt (one
observation, ``torch.set_num_threads(1)``), and a quick assessment on held-out episodes (test
randomisation ranges) of every seed's controller beside the none and oracle baselines.

``--compare`` instead times, in one process and for each ``--threads`` setting, ``--steps``
environment steps per agent of: one reference TD7 (``tests/agent/reference_td7.py``: one agent in
plain torch, driven by a plain loop over its vector env, as the original implementation trains),
one seed through the stage's code (``train_members``), and ``--seeds`` seeds as one agent; it
prints each one's wall time, its extrapolation to the default budget and the ratios. Timings on a shared
machine are noisy: compare figures of the same run, and run it on a quiet machine to quote them.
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

from pipeline.config import PARAMS_FILE, load_params
from pipeline.sim.baselines import make_controller
from pipeline.sim.references import load_references, make_reference_parquet, movement_groups
from pipeline.sim.vector_env import make_vector_env
from pipeline.train.assess import ScriptedPolicy, assess, summary
from pipeline.train.config import case_axes, reference_files, training_params
from pipeline.train.episodes import EpisodeStats
from pipeline.train.export import CONTROLLER_FILE, write_model_dir
from pipeline.train.run import case_members, train, train_members
from tests.agent.reference_td7 import ReferenceTD7


def references(params: dict, tmp: Path) -> tuple[list, str]:
    files = reference_files(training_params(params))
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


def reference_seconds(case: str, params: dict, refs: list, steps: int, seed: int) -> tuple[float, float]:
    """Wall and CPU time of ``steps`` environment steps of one ``ReferenceTD7``, s.

    The loop is the original implementation's, over the vector env: uniform random actions for
    ``start_steps``, then the policy with Gaussian exploration noise; at every episode end the
    reference's checkpoint logic with the transitions collected since its previous call (so that
    it runs the stage's number of updates).
    """
    p = training_params(params)
    cfg, agent_cfg = p.train, p.agent
    env = make_vector_env(refs, p.sim, cfg.num_envs, ranges=cfg.ranges, seed=seed, case=case,
                          assignment="random")
    env = EpisodeStats(env, case_axes(case), rate_hz=1.0 / env.unwrapped.dt)
    n, space = env.num_envs, env.single_action_space
    agent = ReferenceTD7(int(env.single_observation_space.shape[0]), int(space.shape[0]), agent_cfg,
                         n_groups=len(movement_groups(refs)), seed=seed,
                         total_env_steps=cfg.steps if agent_cfg.noise_decay else None)
    rng = np.random.default_rng(seed)
    group = (lambda info: np.asarray(info["group"])) if agent_cfg.per_group_replay else (lambda info: np.zeros(n, int))
    t0, c0 = time.perf_counter(), time.process_time()
    obs, info = env.reset(seed=seed)
    groups, ep_return, t, since = group(info), np.zeros(n), 0, 0
    while t < steps:
        if t < agent_cfg.start_steps:
            action = rng.uniform(-1.0, 1.0, (n, space.shape[0]))
        else:
            action = agent.select_action(obs, noise=rng.standard_normal((n, space.shape[0])))
        next_obs, reward, terminated, truncated, info = env.step((space.low + (action + 1.0) * 0.5 * (space.high - space.low)).astype(space.dtype))
        done = np.flatnonzero(terminated | truncated)
        final_obs = np.array(next_obs, copy=True)
        for i in done:
            final_obs[i] = info["final_obs"][i]
        for i in range(n):
            agent.add(groups[i], obs[i], action[i], final_obs[i], reward[i], terminated[i])
        since += max(0, t + n - max(t, agent_cfg.start_steps))
        t += n
        ep_return += reward
        for i in done:
            if t > agent_cfg.start_steps and agent_cfg.use_checkpoints:
                agent.maybe_train_and_checkpoint(since, ep_return[i])
                since = 0
            ep_return[i] = 0.0
        if t > agent_cfg.start_steps and not agent_cfg.use_checkpoints:
            agent.updates_due += since * agent_cfg.updates_per_transition
            agent.train_and_reset()
            since = 0
        groups[done] = group(info)[done]
        obs = next_obs
        env.drain()
    return time.perf_counter() - t0, time.process_time() - c0


def stage_seconds(case: str, params: dict, refs: list, steps: int, seeds: list[int]) -> tuple[float, float]:
    """Wall and CPU time of ``steps`` environment steps per seed of the stage's training (train_members), s."""
    out = train_members(case_members(case, seeds), training_params(params), refs, progress=False, stop_after=steps)
    return out.wall_s, out.cpu_s


def compare(args: argparse.Namespace, params: dict, refs: list) -> None:
    budget, start = int(params["train"]["steps"]), int(params["agent"]["start_steps"])
    scale = (budget - start) / max(args.steps - start, 1)  # the random warm-up costs little: scale the rest
    print(f"{args.steps} environment steps per agent ({start} random first); default budget {budget} steps per "
          f"agent; median of {args.repeat} interleaved round(s)")
    for threads in args.threads:
        run_params = copy.deepcopy(params)
        run_params["train"]["threads"] = threads
        run_params["train"]["device"] = "cpu"
        runs = {"1 agent, reference TD7": lambda: reference_seconds(args.case, run_params, refs, args.steps, 0),
                "1 seed, stage code": lambda: stage_seconds(args.case, run_params, refs, args.steps, [0]),
                f"{args.seeds} seeds, stage code (one agent)":
                    lambda: stage_seconds(args.case, run_params, refs, args.steps, list(range(args.seeds)))}
        times: dict[str, list[tuple[float, float]]] = {name: [] for name in runs}
        for _ in range(args.repeat):
            for name, fn in runs.items():
                torch.set_num_threads(threads)
                times[name].append(fn())
        base_wall, base_cpu = np.median(np.array(times[next(iter(runs))]), axis=0)
        for name, runs_s in times.items():
            wall, cpu = np.median(np.array(runs_s), axis=0)
            # CPU time is the steadier figure on a shared machine (with 1 thread ≈ the wall time of a quiet one)
            print(f"threads {threads}: {name:38s} wall {wall:6.1f} s ({wall / base_wall:.2f}×), CPU {cpu:6.1f} s "
                  f"({cpu / base_cpu:.2f}× the reference); runs {', '.join(f'{w:.1f}/{c:.1f}' for w, c in runs_s)}; "
                  f"default budget ≈ {wall * scale / 60:.1f} min wall, {cpu * scale / 60:.1f} min CPU")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--params", type=Path, default=PARAMS_FILE)
    p.add_argument("--case", default="EFE")
    p.add_argument("--steps", type=int, default=None, help="shorter run (default: the configured budget)")
    p.add_argument("--episodes", type=int, default=16, help="held-out episodes for the assessment (0: skip)")
    p.add_argument("--override", nargs="*", default=[], help="section.key=value (yaml value), e.g. agent.lr=1e-3")
    p.add_argument("--compare", action="store_true", help="time the reference TD7, 1 seed and --seeds seeds of the stage's code")
    p.add_argument("--seeds", type=int, default=3, help="seeds of the batched run of --compare")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="torch thread settings of --compare")
    p.add_argument("--repeat", type=int, default=1, help="interleaved rounds of --compare (median reported)")
    args = p.parse_args()
    logging.basicConfig(level=logging.WARNING if args.compare else logging.INFO,
                        format="%(asctime)s %(name)s %(message)s", datefmt="%H:%M:%S")

    import yaml

    params = copy.deepcopy(load_params(args.params))
    for item in args.override:
        key, value = item.split("=", 1)
        node = params
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    budget = int(params["train"]["steps"])
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        refs, source = references(params, tmp)
        print(f"references: {len(refs)} recordings from {source}")
        if args.compare:
            compare(args, params, refs)
            return
        out = train(args.case, training_params(params), refs, live_dir=None, progress=True, stop_after=args.steps)
        k = len(out.setup.members)
        rate = k * out.env_steps / out.wall_s
        print(f"training: {k} seed(s) × {out.env_steps} environment steps, {out.training_steps} gradient updates in "
              f"{out.wall_s:.1f} s = {rate:.0f} env steps/s, {sum(out.training_steps) / out.wall_s:.0f} updates/s; "
              f"CPU time {out.cpu_s:.1f} s ({out.setup.cfg.threads} thread(s), {out.setup.device})")
        if out.env_steps < budget:
            last = out.histories[0][-1] if out.histories[0] else {}
            steady = last.get("train/steps_per_s", rate) / k  # per seed
            total = out.wall_s + (budget - out.env_steps) / steady
            print(f"default budget ({budget} steps per seed): ≈ {total / 60:.1f} min (extrapolated at the last window's "
                  f"{steady:.0f} steps/s per seed)")
        else:
            print(f"default budget ({budget} steps per seed): {out.wall_s / 60:.1f} min")
        modules = []
        for i, m in enumerate(out.setup.members):
            model = write_model_dir(tmp / m.name, out.setup.agent.export_modules(i), out.setup.env(i), {"case": args.case})
            modules.append((m, torch.jit.load(str(model / CONTROLLER_FILE))))
        med, p99 = latency_ms(modules[0][1], out.setup.spec["obs_dim"])
        print(f"controller.pt latency, one control step on 1 core: median {med:.3f} ms, p99 {p99:.3f} ms (budget 25 ms at 40 Hz)")
        if args.episodes:
            env_f_max = out.setup.env(0).unwrapped.f_max
            sim = params.get("sim", {})
            controllers = [(f"td7 seed {m.seed}", ScriptedPolicy(module, env_f_max)) for m, module in modules]
            for name, ctrl in (*controllers, ("none", make_controller("none")), ("oracle", make_controller("oracle"))):
                res = assess(ctrl, refs, sim, args.case, episodes=args.episodes)
                print(f"held-out ({args.episodes} episodes, test ranges) {name:10s}: {summary(res)}")


if __name__ == "__main__":
    main()
