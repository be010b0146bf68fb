"""TD7 gradient updates per second, and the exported controller's latency (`python -m bench.agent`).

Sizes: original TD7 (256 wide, batch 256, one buffer) and the paper's (zs/encoder 300, critic 320,
actor 300, 8 movement sub-buffers × 128), observation 80 and action 7 as in the exoskeleton
environment, replay filled with 100k random transitions. Each figure: ``--repeats`` timings of
``--updates`` updates after a warm-up; best and median are printed (the machine may be shared:
the median is the honest figure, the best the least disturbed one). Reference (the original
authors' TD7 code, their ``TD7.py``, measured on this 2-core machine at the original sizes): 12.6
updates/s with 1 thread and 19.9 with 2, while this project's agent ran 14.6 and 25.7 in the same
run (1.16× / 1.29×). On CPU it also prints the FLOPs of one update (torch's ``FlopCounterMode``)
and the measured float32 GEMM rate: their ratio is the most updates/s this CPU allows without
changing what is computed.

The baseline is the reference TD7 of the tests (``tests/agent/reference_td7.py``: one agent in
plain torch, laid out as the original implementation: two separate critic heads, for-loop Adam, a
numpy replay whose sampled rows are copied into tensors on every update), computing the same
update. Single rows: ``TD7`` with one member beside it (paired speed-up). Batched rows:
agent-updates per second (K × updates/s) of one ``TD7`` of K = 1, 3, 15 members beside K
separate reference agents updated in turn, timed interleaved in the same run, and their ratio
(median of paired repeats), at the default agent's sizes (``agent:`` of params.yaml: 32 wide,
batch 128) and at the original sizes (K = 3), for each thread setting.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from pipeline.agent import TD7, TD7Config
from pipeline.config import PARAMS_FILE, load_params, section
from tests.agent.reference_td7 import ReferenceTD7
from tests.shipped import td7_config  # the original TD7 (conf/agent/td7.yaml)

OBS_DIM, ACTION_DIM = 80, 7

SIZES = {
    "original (256, batch 256)": dict(cfg={}, n_groups=1),
    "paper (300/320, 8 × 128)": dict(
        cfg=dict(zs_dim=300, encoder_hidden=300, critic_hidden=320, actor_hidden=300, weight_decay=1e-7,
                 per_group_replay=True, group_capacity=250_000, batch_per_group=128),
        n_groups=8,
    ),
}


def _random_transitions(rng: np.random.Generator, n: int, n_groups: int) -> tuple:
    obs = rng.standard_normal((n, OBS_DIM), dtype=np.float32)
    return (np.arange(n) % n_groups, obs, rng.uniform(-1, 1, (n, ACTION_DIM)), rng.standard_normal(n),
            obs + 0.01 * rng.standard_normal((n, OBS_DIM), dtype=np.float32), rng.random(n) < 0.01)


def make_pair(cfg: TD7Config, k: int, n_groups: int, fill: int, device: str,
              reference: bool = True) -> tuple[TD7, list[ReferenceTD7]]:
    """K members as one ``TD7`` and as K reference agents (none without ``reference``); member k
    and reference k get the same ``fill`` random transitions."""
    agent = TD7(OBS_DIM, ACTION_DIM, cfg, seeds=range(k), n_groups=n_groups, device=device)
    refs = [ReferenceTD7(OBS_DIM, ACTION_DIM, cfg, n_groups, seed=s, device=device) for s in range(k)] if reference else []
    rngs = [np.random.default_rng(s) for s in range(k)]
    chunk = 1000
    for _ in range(0, fill, chunk):
        data = [_random_transitions(r, chunk, agent.n_groups) for r in rngs]
        agent.store(*(np.stack([d[j] for d in data]) for j in range(6)))
        for ref, (group, obs, action, reward, next_obs, done) in zip(refs, data):
            for row in zip(group, obs, action, next_obs, reward, done):
                ref.add(*row)
    return agent, refs


class _InTurn:
    """K separate reference agents, one update each in turn (K seeds trained the plain way)."""

    def __init__(self, agents: list[ReferenceTD7]):
        self.agents = agents

    def train_step(self) -> None:
        for agent in self.agents:
            agent.train()


def batched_rows(label: str, cfg: TD7Config, ks: list[int], args) -> None:
    """Agent-updates/s of K batched members beside K separate reference agents, per thread setting, paired ratio."""
    for k in ks:
        batch, separate = make_pair(cfg, k, 1, args.fill, args.device)
        for threads in args.threads:
            torch.set_num_threads(threads)
            rates = updates_per_second([batch, _InTurn(separate)], args.updates, args.repeats, args.warmup, args.device)
            ratio = statistics.median(a / b for a, b in zip(*rates))
            print(f"{label} K = {k:2d} threads {threads}: batched {k * statistics.median(rates[0]):7.1f}, separate "
                  f"references {k * statistics.median(rates[1]):7.1f} agent-updates/s median; batched / separate "
                  f"{ratio:.2f}× (paired repeats)", flush=True)
        del batch, separate


def _update(agent) -> None:
    """One update: ``train()`` of a reference agent, ``train_step()`` of a ``TD7`` or an ``_InTurn``."""
    (agent.train if isinstance(agent, ReferenceTD7) else agent.train_step)()


def _rate(agent, updates: int, sync) -> float:
    t0 = time.perf_counter()
    for _ in range(updates):
        _update(agent)
    sync()
    return updates / (time.perf_counter() - t0)


def updates_per_second(agents: list, updates: int, repeats: int, warmup: int, device: str = "cpu") -> list[list[float]]:
    """Rates of each agent, timed in turn within every repeat (so that load drifts hit all alike)."""
    sync = torch.cuda.synchronize if device == "cuda" else (lambda: None)
    for agent in agents:
        for _ in range(warmup):
            _update(agent)
    sync()
    rates: list[list[float]] = [[] for _ in agents]
    for _ in range(repeats):
        for k, agent in enumerate(agents):
            rates[k].append(_rate(agent, updates, sync))
    return rates


def flops_per_update(agent) -> float:
    """FLOPs of one update, averaged over a critic-only and a critic + actor update (torch's counter)."""
    from torch.utils.flop_counter import FlopCounterMode

    total = 0
    for _ in range(2):  # the actor learns every policy_update_interval = 2 updates
        with FlopCounterMode(display=False) as counter:
            _update(agent)
        total += counter.get_total_flops()
    return total / 2


def matmul_gflops(threads: int, repeats: int = 200) -> float:
    """Measured float32 GEMM rate at the networks' shapes (batch 256 × 512 × 512), GFLOP/s."""
    torch.set_num_threads(threads)
    x, w = torch.randn(256, 512), torch.randn(512, 512)
    for _ in range(20):
        x @ w
    t0 = time.perf_counter()
    for _ in range(repeats):
        x @ w
    return 2 * 256 * 512 * 512 * repeats / (time.perf_counter() - t0) / 1e9


def policy_latency_ms(agent: TD7, repeats: int = 2000) -> tuple[float, float]:
    """Median and 99th percentile latency of one TorchScript control step (batch 1) in ms."""
    policy = torch.jit.script(agent.export_modules(0)["policy"])
    obs = torch.randn(1, OBS_DIM)
    times = []
    with torch.no_grad():
        for _ in range(100):
            policy(obs)
        for _ in range(repeats):
            t0 = time.perf_counter()
            policy(obs)
            times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times)), float(np.percentile(times, 99))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--fill", type=int, default=100_000)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    parser.add_argument("--no-baseline", action="store_true", help="single rows: skip the reference TD7")
    parser.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 3, 15], help="members of the batched rows")
    parser.add_argument("--rows", nargs="+", default=["single", "batched", "latency"],
                        choices=["single", "batched", "latency"])
    args = parser.parse_args(argv)
    print(f"device {args.device}; {args.repeats} × {args.updates} updates after {args.warmup} warm-up")
    print("reference: the original authors' TD7.py on this 2-core machine, original sizes: 12.6 updates/s with "
          "1 thread, 19.9 with 2; this project's agent in the same run 14.6 / 25.7 (1.16× / 1.29×)")
    if "batched" in args.rows:
        default = TD7Config.from_dict(section(load_params(PARAMS_FILE), "agent"))
        batched_rows(f"default agent ({default.critic_hidden} wide, batch {default.batch_size})", default, args.ks, args)
        batched_rows("original (256, batch 256)", td7_config(), [3], args)
    for name in args.sizes if "single" in args.rows else []:
        with_reference = name.startswith("original") and not args.no_baseline
        agent, refs = make_pair(td7_config(**SIZES[name]["cfg"]), 1, SIZES[name]["n_groups"], args.fill, args.device,
                                reference=with_reference)
        agents, labels = [agent, *refs], [name, "  reference TD7 (same sizes)"][:1 + len(refs)]
        if args.device == "cpu":
            flops = [flops_per_update(a) for a in agents]
            print(f"{name}: {flops[0] / 1e9:.2f} GFLOP per update" + (
                f" (reference {flops[1] / 1e9:.2f})" if len(flops) > 1 else ""), flush=True)
            for threads in args.threads:
                peak = matmul_gflops(threads)
                print(f"  float32 GEMM {peak:5.1f} GFLOP/s with {threads} thread(s): at most "
                      f"{peak * 1e9 / flops[0]:.1f} updates/s if the update were nothing but GEMMs", flush=True)
        for threads in args.threads:
            torch.set_num_threads(threads)
            rates = updates_per_second(agents, args.updates, args.repeats, args.warmup, args.device)
            for label, r in zip(labels, rates):
                print(f"{label:32s} threads {threads}: {statistics.median(r):6.1f} updates/s median, "
                      f"{max(r):6.1f} best", flush=True)
            if len(rates) == 2:
                ratios = [a / b for a, b in zip(*rates)]
                print(f"{'  speed-up over the reference':32s} threads {threads}: {statistics.median(ratios):.2f}× median "
                      f"(paired repeats)", flush=True)
    if "latency" not in args.rows:
        return
    torch.set_num_threads(1)
    med, p99 = policy_latency_ms(TD7(OBS_DIM, ACTION_DIM, td7_config()))
    print(f"exported controller (TorchScript, 1 thread, batch 1): {med:.3f} ms median, {p99:.3f} ms p99 "
          f"(budget 25 ms at 40 Hz)")


if __name__ == "__main__":
    main()
