"""Physics hot path timings (H4): torque matrix, ZOH step, resets, tremor generation, rendering.

Run: ``python -m bench.physics``. Prints µs per call for N environments (default 64), best of
repeats, CPU time of this process (so that other load on a shared machine inflates it less).
"""

from __future__ import annotations

import argparse
import os
import time
import timeit

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pipeline.sim.anatomy import JointDynamics, sample_anatomy  # noqa: E402
from pipeline.sim.env_config import sim_with  # noqa: E402
from pipeline.sim.exo import CableExo, torques  # noqa: E402
from pipeline.sim.randomisation import sample_episode_params  # noqa: E402
from pipeline.sim.tremor import TremorGenerator, axis_mask  # noqa: E402


def _us(fn, number: int) -> float:
    best = min(timeit.repeat(fn, number=number, repeat=7, timer=time.process_time))
    return best / number * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=64, help="environments in the batch")
    args = parser.parse_args()
    n = args.n
    rng = np.random.default_rng(0)
    physics = sim_with().physics  # the shipped configuration (conf/)
    nominal = physics.anatomy.matrices()
    exo = CableExo(physics.exo, physics.body.hand_length)
    dyn = JointDynamics(physics.dt, *nominal, n=n)
    q = rng.uniform(-1.0, 1.0, size=(n, 7))
    shifts = rng.uniform(-0.02, 0.02, size=(n, exo.n_cables, 3))
    x, tau = np.zeros((n, 14)), rng.normal(size=(n, 7))
    forces = rng.uniform(0, 1, size=(n, exo.n_cables)) * exo.f_max
    m = exo.torque_matrix(q, shifts)

    t_matrix = _us(lambda: exo.torque_matrix(q, shifts), 300)
    t_step = _us(lambda: dyn.step(x, tau), 2000)
    t_torque = _us(lambda: torques(m, forces), 2000)
    t_points = _us(lambda: exo.cable_points(q, shifts), 300)
    t_joints = _us(lambda: exo.joint_positions(q), 300)
    t_all = _us(lambda: exo.evaluate(q, shifts), 300)
    hot = t_matrix + t_step + t_torque
    print(f"N = {n} environments, one core, CPU µs per batched call (best of 7)")
    print(f"  torque_matrix (with shifts)   {t_matrix:8.1f}")
    print(f"  JointDynamics.step            {t_step:8.1f}")
    print(f"  torques = M·F                 {t_torque:8.1f}")
    print(f"  hot path total                {hot:8.1f}  -> {n / hot * 1e6:,.0f} env steps/s for the physics alone")
    print(f"  cable_points                  {t_points:8.1f}")
    print(f"  joint_positions               {t_joints:8.1f}")
    print(f"  evaluate (M, p1, p2, joints)  {t_all:8.1f}  (one FK for all three)")

    I, D, K = sample_anatomy(rng, (0.9, 1.1), n, nominal)
    t_set = _us(lambda: dyn.set(np.arange(n), I, D, K), 3) / n
    gen, ranges = TremorGenerator(physics.tremor), physics.randomisation.train
    mask = axis_mask("EFE")
    t_episode = _us(lambda: gen.episode(rng, 350, physics.dt, mask,
                                        sample_episode_params(rng, ranges, exo.n_cables, nominal).tremor), 50)
    print(f"  reset, per env: ZOH re-discretisation (expm) {t_set:8.1f}, params + 350-step tremor {t_episode:8.1f}")

    from pipeline.sim.bullet import ArmScene

    with ArmScene(exo, physics.body) as scene:
        scene.render(q[0], forces[0])
        t0 = time.perf_counter()
        for _ in range(10):
            scene.render(q[0], forces[0], 320, 240)
        print(f"  render 320x240 (ER_TINY_RENDERER), wall ms  {(time.perf_counter() - t0) / 10 * 1e3:8.1f}")


if __name__ == "__main__":
    main()
