"""Scale-out: env steps/s of the local backend and of Ray with 1 and 2 workers, in one run.

On the paper's settings (``examples/mlsh_scara.yaml``: 8 environments, 200 steps per
episode, 1,600 samples per iteration; joint phase, so both PPO levels learn):

- collection alone (``Collector.collect``), the three backends interleaved round by
  round, and checked to give bit-identical arrays;
- whole training iterations (``Trainer``), split into collection and learner time;
- the per-step costs of ``docs/scaling.md``'s cost model: environment step, policy
  evaluation, learner update per sample, and per iteration the object-store transfer
  (payload put, call round trip, result bytes, the learner's join); the model's
  prediction for 1 and 2 workers is printed beside the measurement.

Ray runs locally (``ray.init(num_cpus=3)``: 3 logical CPUs so that the 1-worker and the
2-worker collectors can stay up side by side; only one of them works at a time, so at
most 2 processes step environments on this 2-core machine).

Run: ``python benchmarks/bench_scaling.py [--markdown docs/benchmarks.md] [--rounds 5]``
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import pickle
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import best_of, machine, write_section

from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.rollout.collectors import LocalCollector, make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster, TaskVector
from modrobot.learning.rollout.ray_backend import RayCollector

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "examples" / "mlsh_scara.yaml"


def config(iterations: int) -> TrainConfig:
    """The paper's settings, in the joint phase, without periodic evaluations."""
    cfg = TrainConfig.from_yaml(CONFIG)
    per_iter = cfg.num_envs * 200
    return TrainConfig.from_dict(
        {
            **cfg.to_dict(),
            "warmup": 0,
            "total_steps": iterations * per_iter,
            "max_minutes": 0.0,
            "eval_every": 10**6,
            "eval_episodes": 1,
            "checkpoint_every": 10**6,
        }
    )


class Timed:
    """A collector that records how long each ``collect`` takes [s]."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.times: list[float] = []

    def collect(self, *args: Any) -> dict[str, np.ndarray]:
        start = time.perf_counter()
        out: dict[str, np.ndarray] = self.inner.collect(*args)
        self.times.append(time.perf_counter() - start)
        return out

    def close(self) -> None:
        """The inner collector is closed by its owner."""


def snapshot(cfg: TrainConfig, obs_dim: int, act_dim: int) -> tuple[Any, list[Any], Any]:
    """A policy snapshot as the trainer sends it: actor, one master per env, normalizer."""
    policy = Hierarchy.for_config(cfg, obs_dim, act_dim, None)
    obs = np.random.default_rng(0).normal(size=(100, obs_dim))
    policy.normalizer.update(obs, np.ones_like(obs))
    per_worker = [NumpyMaster(policy.new_master()) for _ in range(cfg.workers)]
    masters = [m for m in per_worker for _ in range(cfg.envs_per_task)]
    return NumpyActor(policy.subs, policy.critic), masters, policy.normalizer


def _spin(n: int) -> float:
    start = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - start


def parallel_capacity(n: int = 3_000_000) -> float:
    """How many cores two busy processes get right now (2.0 on an idle 2-core machine)."""
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1000, 1000])  # start-up
        alone = min(pool.map(_spin, [n])[0] for _ in range(3))
        start = time.perf_counter()
        pool.map(_spin, [n, n])
        together = time.perf_counter() - start
    return 2 * alone / together


def env_step_cost(cfg: TrainConfig, steps: int = 400) -> float:
    """Seconds per environment step of a TaskVector (MuJoCo and the task's wrapper)."""
    envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs)
    envs.reset([i % 4 for i in range(cfg.num_envs)], seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, cfg.num_envs, envs.act_dim)).astype(np.float32)
    it = iter(range(10**9))
    per_call = best_of(lambda: envs.step(actions[next(it) % steps]), repeat=5, number=steps // 5)
    return per_call / cfg.num_envs


def measure_collection(
    cfg: TrainConfig, backends: dict[str, Any], rounds: int, payload: tuple[Any, list[Any], Any]
) -> dict[str, float]:
    """Median seconds per collect call of each backend, interleaved round by round."""
    tasks = [i % 4 for i in range(cfg.num_envs)]
    times: dict[str, list[float]] = {name: [] for name in backends}
    for r in range(rounds + 1):
        results = {}
        for name, c in backends.items():
            start = time.perf_counter()
            results[name] = c.collect(tasks, *payload, r)
            if r:  # round 0 warms up
                times[name].append(time.perf_counter() - start)
        first = next(iter(results.values()))
        for name, got in results.items():
            for key in first:
                if not np.array_equal(got[key], first[key]):
                    raise SystemExit(f"{name}: {key} differs from the local backend's")
    return {name: statistics.median(t) for name, t in times.items()}


def measure_training(
    cfg: TrainConfig, backends: dict[str, Any], rounds: int
) -> dict[str, tuple[float, float]]:
    """Median (iteration time, collect time) [s] of each backend over short runs."""
    out: dict[str, tuple[list[float], list[float]]] = {n: ([], []) for n in backends}
    weights: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for name, c in backends.items():
                timed = Timed(c)
                rows: list[dict[str, Any]] = []
                run = Path(tmp) / f"{name}-{r}"
                trainer = Trainer(
                    cfg, run, progress=False, collector=timed, on_iteration=rows.append
                )
                trainer.train()
                per_iter = cfg.num_envs * trainer.horizon
                for row, collect in list(zip(rows, timed.times, strict=False))[1:]:
                    out[name][0].append(per_iter / row["steps_per_s"])
                    out[name][1].append(collect)
                weights[name] = trainer.policy.subs.state_dict()
    first = next(iter(weights.values()))
    for name, w in weights.items():
        if any(not np.array_equal(w[k].numpy(), first[k].numpy()) for k in first):
            raise SystemExit(f"{name}: the trained weights differ from the local backend's")
    return {n: (statistics.median(a), statistics.median(b)) for n, (a, b) in out.items()}


def transfer_costs(
    ray: Any, collector: RayCollector, payload: tuple[Any, list[Any], Any]
) -> dict[str, float]:
    """Per iteration: payload bytes and put time, call round trip; result bytes."""
    put = best_of(lambda: ray.put(payload), repeat=7, number=20)
    actor = collector.actors[0]
    rtt = best_of(lambda: ray.get(actor.ready.remote()), repeat=7, number=20)
    parts: list[dict[str, np.ndarray]] = []
    join_times: list[float] = []
    original = collector._join

    def timed_join(ps: list[dict[str, np.ndarray]], a: Any) -> dict[str, np.ndarray]:
        parts.extend({k: v.copy() for k, v in p.items()} for p in ps)
        start = time.perf_counter()
        out = original(ps, a)
        join_times.append(time.perf_counter() - start)
        return out

    collector._join = timed_join  # type: ignore[method-assign]
    tasks = [i % 4 for i in range(collector.cfg.num_envs)]
    for r in range(5):
        collector.collect(tasks, *payload, r)
    collector._join = original  # type: ignore[method-assign]
    result_bytes = sum(len(pickle.dumps(p, protocol=5)) for p in parts[: collector.workers])
    return {
        "payload_bytes": float(len(pickle.dumps(payload, protocol=5))),
        "put_s": put,
        "rtt_s": rtt,
        "result_bytes": float(result_bytes),
        "join_s": statistics.median(join_times),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of each measurement")
    args = parser.parse_args()

    import ray

    load_before = os.getloadavg()[0]
    capacity = parallel_capacity()
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(
        num_cpus=3, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING
    )
    cfg = config(iterations=4)
    local = LocalCollector(cfg, 200)
    horizon = local.horizon
    samples = cfg.num_envs * horizon
    backends: dict[str, Any] = {
        "local": local,
        "ray, 1 worker": RayCollector(cfg, horizon, workers=1),
        "ray, 2 workers": RayCollector(cfg, horizon, workers=2),
    }
    try:
        payload = snapshot(cfg, local.envs.obs_dim, local.envs.act_dim)
        c_env = env_step_cost(cfg)
        collect = measure_collection(cfg, backends, args.rounds, payload)
        train = measure_training(cfg, backends, max(2, args.rounds // 2))
        xfer = transfer_costs(ray, backends["ray, 1 worker"], payload)
    finally:
        for c in backends.values():
            c.close()
        ray.shutdown()
    load_after = os.getloadavg()[0]
    capacity = min(capacity, parallel_capacity())

    c_collect = collect["local"] / samples  # env step + policy, per sample
    c_policy = c_collect - c_env
    iter_local, collect_local = train["local"]
    c_learn = (iter_local - collect_local) / samples
    c_join = xfer["join_s"] / samples
    fixed = xfer["put_s"] + xfer["rtt_s"]
    bytes_per_sample = xfer["result_bytes"] / samples

    def model(workers: float, cores: float = math.inf) -> float:
        """Predicted seconds per training iteration with ``workers`` Ray workers sharing
        ``cores`` cores."""
        return samples * (c_collect / min(workers, cores) + c_join + c_learn) + fixed

    print(
        f"machine: {machine()}; load average {load_before:.2f} before, {load_after:.2f} after; "
        f"two busy processes got {capacity:.2f} cores"
    )
    print(
        f"per sample: env step {c_env * 1e6:.0f} µs, policy {c_policy * 1e6:.0f} µs, "
        f"learner {c_learn * 1e6:.0f} µs, join {c_join * 1e6:.1f} µs; "
        f"result {bytes_per_sample:.0f} B"
    )
    print(
        f"per iteration: payload {xfer['payload_bytes'] / 1e3:.0f} kB, put "
        f"{xfer['put_s'] * 1e3:.2f} ms, call round trip {xfer['rtt_s'] * 1e3:.2f} ms"
    )
    rows = []
    for name in backends:
        workers = 0 if name == "local" else int(name.split()[1])
        it, col = train[name]
        free = model(workers) if workers else samples * (c_collect + c_learn)
        had = model(workers, capacity) if workers else free
        rows.append(
            f"| {name} | {samples / collect[name]:,.0f} | {samples / it:,.0f} | "
            f"{col:.3f} | {it - col:.3f} | {samples / free:,.0f} | {samples / had:,.0f} |"
        )
        print(
            f"{name}: collect {samples / collect[name]:,.0f} steps/s, training "
            f"{samples / it:,.0f} steps/s (collect {col:.3f} s + learner {it - col:.3f} s per "
            f"iteration), model {samples / free:,.0f} steps/s with a free core per worker, "
            f"{samples / had:,.0f} with the {capacity:.2f} cores this run had"
        )
    print("collections and trained weights identical on all backends: yes")

    forecast = []
    for workers in (1, 2, 4, 8, 16, 32, 64):
        forecast.append(
            f"| {workers} | {samples / model(workers):,.0f} | {model(1) / model(workers):.2f} | "
            f"{samples * (c_collect + c_learn) / model(workers):.2f} |"
        )
    bound = 1 / (c_join + c_learn + fixed / samples)
    lines = [
        "## Scale-out (Ray)",
        "",
        f"Measured with `python benchmarks/bench_scaling.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')} (load average {load_before:.1f} before, "
        f"{load_after:.1f} after; two busy processes got {capacity:.2f} of the 2 cores, the "
        "lower of a check before and one after). The paper's settings "
        "(`examples/mlsh_scara.yaml`): "
        f"{cfg.num_envs} environments x {horizon} steps = {samples:,} samples per iteration, "
        "joint phase (both PPO levels learn). Ray runs locally; the backends are measured "
        "in the same run, interleaved. Every backend collected bit-identical arrays and "
        "trained bit-identical weights.",
        "",
        "| backend | collection, env steps/s | training, env steps/s | collect s/iter | "
        "learner s/iter | model, a core per worker | model, the cores this run had |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        *rows,
        "",
        "Per-step costs (the inputs of the cost model in [scaling.md](scaling.md)):",
        "",
        "| cost | value |",
        "| --- | ---: |",
        f"| environment step (MuJoCo, 20 substeps, and the task) | {c_env * 1e6:.0f} µs |",
        f"| policy evaluation and bookkeeping per step (NumPy) | {c_policy * 1e6:.0f} µs |",
        f"| learner update per sample (reward scaling, GAE, PPO of masters and sub-policies, "
        f"{cfg.epochs} epochs) | {c_learn * 1e6:.0f} µs |",
        f"| learner join per sample (concatenate, critic over the batch) | {c_join * 1e6:.1f} µs |",
        f"| result size per sample | {bytes_per_sample:.0f} B |",
        f"| weights payload per iteration (`ray.put`) | {xfer['payload_bytes'] / 1e3:.0f} kB, "
        f"{xfer['put_s'] * 1e3:.2f} ms |",
        f"| actor call round trip | {xfer['rtt_s'] * 1e3:.2f} ms |",
        "",
        "What the model predicts with enough cores (one per worker, same per-step costs; "
        f"{samples:,} samples per iteration):",
        "",
        "| Ray workers | training, env steps/s | speed-up over 1 worker | over the local backend |",
        "| ---: | ---: | ---: | ---: |",
        *forecast,
        "",
        f"The bound with unlimited workers is {bound:,.0f} env steps/s: the single learner's "
        "update and the join.",
    ]
    for line in forecast:
        print(line)
    print(f"bound: {bound:,.0f} env steps/s")
    if args.markdown:
        write_section(args.markdown, "bench-scaling", "\n".join(lines))
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
