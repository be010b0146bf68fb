"""Environment figures (H5): steps/s batched and single, and the baselines' tremor suppression.

Run: ``python -m bench.env`` (``make bench-env``). Prints

- steps/s of the batched env (N = 64, one core, CPU time of this process) in both observation
  modes, and of one ``gymnasium.make("TremorExo-v0")`` env (targets: ≥ 50,000 and ≥ 5,000; the
  authors' environment runs 646 steps/s on this machine), with the ``sim`` section of params.yaml
  (the default layout, reward and observation);
- for each single tremor axis (SFE, SAA, SEIR, EFE), testing ranges, one episode per recording per
  seed: the tremor-band (3–13 Hz) power reduction of the joint deviation on that axis against the
  same episode without the exoskeleton (the twin), for the ``oracle`` (the ceiling of the actuator
  layout) and the ``classical`` controller: median [quartiles] over episodes, %, for each layout of
  ``--layouts`` (default: params.yaml's, then the paper's).

References: ``processed/reference/*.parquet`` where present, else the synthetic fixture.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from scipy.signal import welch  # noqa: E402

import pipeline.sim  # noqa: E402,F401
from pipeline.arm import JOINTS  # noqa: E402
from pipeline.config import CONF_DIR, load_params  # noqa: E402
from pipeline.sim.baselines import make_controller  # noqa: E402
from pipeline.sim.references import load_references, make_reference_parquet  # noqa: E402
from pipeline.sim.vector_env import make_vector_env  # noqa: E402
from pipeline.train.config import reference_files, training_params  # noqa: E402

AXES = ("SFE", "SAA", "SEIR", "EFE")
BAND_HZ = (3.0, 13.0)


def _references(params: dict | None = None):
    """The reference recordings: with ``params``, those of ``train.subjects`` (the evaluation's
    episodes) where they exist; else every one of ``processed/reference``; else the synthetic fixture."""
    processed = Path("processed/reference")
    files = reference_files(training_params(params)) if params else []
    if files and all(f.exists() for f in files):
        return load_references(files), ", ".join(map(str, files))
    if sorted(processed.glob("*.parquet")):
        return load_references(processed), str(processed)
    tmp = tempfile.mkdtemp(prefix="bench_env_")
    return load_references([make_reference_parquet(tmp)]), "synthetic fixture (processed/reference absent)"


def _sim(base: dict, mode: str | None = None, layout: str | None = None) -> dict:
    """params.yaml's ``sim`` with another observation mode and/or actuator layout (conf/sim/exo/)."""
    import copy

    import yaml

    sim = copy.deepcopy(base)
    if mode is not None:
        sim["env"]["observation"]["mode"] = mode
    if layout is not None:
        sim["exo"] = yaml.safe_load((CONF_DIR / "sim" / "exo" / f"{layout}.yaml").read_text())
    return sim


def batched_steps_per_s(refs, sim: dict, n: int, mode: str, steps: int) -> float:
    env = make_vector_env(refs, _sim(sim, mode), n, seed=0)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, env.n_cables)).astype(np.float32)
    for a in actions[:20]:
        env.step(a)
    t0 = time.process_time()
    for a in actions:
        env.step(a)
    return n * steps / (time.process_time() - t0)


def single_steps_per_s(refs, sim: dict, steps: int) -> float:
    env = gym.make("TremorExo-v0", references=refs, sim_cfg=sim)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, env.action_space.shape[0])).astype(np.float32)
    t0 = time.process_time()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.process_time() - t0)


def _band_power(x: np.ndarray, fs: float) -> float:
    f, p = welch(x, fs=fs, nperseg=min(64, x.size))
    return float(p[(f >= BAND_HZ[0]) & (f <= BAND_HZ[1])].sum())


def suppression(refs, sim: dict, name: str, axis: str, seeds: int) -> np.ndarray:
    """Band-power reduction (fraction) per episode: one episode per recording per seed."""
    mode = "sensor" if name == "classical" else "paper"
    env = make_vector_env(refs, _sim(sim, mode), len(refs), "test", 0, axis, "fixed")
    ctrl = make_controller(name, env)
    j = JOINTS.index(axis)
    out = []
    for seed in range(seeds):
        obs, _ = env.reset(seed=1000 + seed)
        ctrl.reset(env.num_envs, seed)
        dev, free = [[] for _ in refs], [[] for _ in refs]
        done = np.zeros(env.num_envs, bool)
        while not done.all():
            obs, _, term, trunc, info = env.step(ctrl.act(obs, env))
            for i in np.flatnonzero(~done):
                dev[i].append(info["deviation"][i, j])
                free[i].append(info["deviation_free"][i, j])
            done |= term | trunc
        fs = 1.0 / env.dt
        out += [1.0 - _band_power(np.array(d), fs) / _band_power(np.array(f), fs) for d, f in zip(dev, free)]
    return np.array(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=64)
    parser.add_argument("--steps", type=int, default=400, help="batched steps timed")
    parser.add_argument("--single-steps", type=int, default=20000)
    parser.add_argument("--seeds", type=int, default=2, help="episodes per recording for suppression")
    parser.add_argument("--layouts", nargs="+", default=None, help="conf/sim/exo layouts for suppression")
    args = parser.parse_args()
    refs, source = _references()
    sim = load_params()["sim"]
    print(f"references: {len(refs)} recordings from {source}; layout {sim['exo']['name']} (params.yaml); "
          "CPU time of this process (shared machine: noisy)")
    for mode in ("paper", "sensor"):
        sps = batched_steps_per_s(refs, sim, args.n, mode, args.steps)
        print(f"batched N={args.n} ({mode} obs): {sps:,.0f} steps/s   (target >= 50,000)")
    sps = single_steps_per_s(refs, sim, args.single_steps)
    print(f"single gymnasium.make env: {sps:,.0f} steps/s   (target >= 5,000; authors' 646)")
    layouts = args.layouts or list(dict.fromkeys([sim["exo"]["name"], "paper"]))
    for layout in layouts:
        print(f"layout {layout}: tremor-band ({BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz) power reduction of the joint deviation, "
              f"test ranges, {args.seeds} x {len(refs)} episodes per axis: median [25 %, 75 %]")
        for name in ("oracle", "classical"):
            for axis in AXES:
                t0 = time.perf_counter()
                r = 100.0 * suppression(refs, _sim(sim, layout=layout), name, axis, args.seeds)
                q1, med, q3 = np.percentile(r, [25, 50, 75])
                print(f"  {name:9s} {axis:4s}: {med:6.1f} % [{q1:6.1f}, {q3:6.1f}]   ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
