"""Training speed against the physics limit, measured in one run.

Collection (this file's ``collection`` section): env steps/s of ``collect`` (one
iteration's rollouts, ``modrobot/learning/rollout/numpy_actor.py``) on the example
training configs, with the environments stepped one by one (``TaskVector(batched=False)``,
the path before batching) and in MuJoCo batches on 1 thread and on the CPUs this process
may use; beside them, the physics limit: ``mujoco.rollout`` of 16 environments of the
4 DoF SCARA, 20 substeps per control step, a control held over the substeps, on as many
threads. Every variant is run round by round, interleaved, so that load on the machine
hits them alike, and every collection is checked to give the per-env path's arrays to
the bit. The ratios to the limit are the numbers to read; absolute steps/s depend on the
machine and its load.

Run: ``python benchmarks/bench_speed.py [--markdown docs/benchmarks.md] [--rounds 5]``
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import statistics
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine, write_section

from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout.collectors import (
    LocalCollector,
    make_taskset_factory,
    physics_threads,
)
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster, TaskVector, collect

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ("mlsh_scara.yaml", "mlsh_scara_joint.yaml")
PPO: tuple[str, dict[str, Any]] = ("mlsh_scara.yaml", {"algorithm": "ppo"})
RAW_ENVS = 16
SUBSTEPS = 20


# ---------------------------------------------------------------------- collection
def physics_limit(threads: int, rounds: int = 20) -> float:
    """Env steps/s of ``mujoco.rollout``: 16 envs of the 4 DoF SCARA, 20 substeps each,
    ``threads`` threads (persistent pool), one call per control period."""
    with Physics(threads) as physics:
        return RAW_ENVS * rounds / physics.run(rounds)[0]


class Physics:
    """The physics limit's rollouts (:func:`physics_limit`), set up once and run as
    often as asked: :meth:`sample` measures the limit between a run's iterations."""

    def __init__(self, threads: int) -> None:
        cfg = TrainConfig.from_yaml(ROOT / "examples" / "mlsh_scara.yaml")
        ts = make_taskset_factory(cfg)()
        task = ts.tasks[ts.index("4dof_O")]
        task.reset(seed=0)
        m, full = task.model, mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.start = np.empty((RAW_ENVS, mujoco.mj_stateSize(m, full)))
        mujoco.mj_getState(m, task.data, self.start[0], full)
        self.start[:] = self.start[0]
        self.control = np.tile(task.data.ctrl, (RAW_ENVS, SUBSTEPS, 1))
        self.out = np.empty((RAW_ENVS, SUBSTEPS, self.start.shape[1]))
        self.sensors = np.empty((RAW_ENVS, SUBSTEPS, 0))
        self.pool = rollout.Rollout(nthread=threads if threads > 1 else 0)
        self.datas = [mujoco.MjData(m) for _ in range(max(threads, 1))]
        self.models = [m] * RAW_ENVS
        self.steps, self.seconds = 0, 0.0

    def run(self, rounds: int) -> tuple[float, float]:
        """Wall and CPU seconds (of this thread) of ``rounds`` control periods."""
        state = self.start.copy()
        start, cpu = time.perf_counter(), time.thread_time()
        for _ in range(rounds):
            self.pool.rollout(
                self.models, self.datas, state, self.control, state=self.out,
                sensordata=self.sensors, skip_checks=True, nstep=SUBSTEPS,
            )  # fmt: skip
            state[:] = self.out[:, -1]
        return time.perf_counter() - start, time.thread_time() - cpu

    def sample(self, rounds: int = 10) -> float:
        """Measure the limit once more (into :attr:`limit`), after :data:`PAUSE_S` idle
        (torch's threads stop spinning by then); the seconds this took, pause included."""
        start = time.perf_counter()
        time.sleep(PAUSE_S)
        seconds = self.run(rounds)[0]
        self.steps += RAW_ENVS * rounds
        self.seconds += seconds
        return time.perf_counter() - start

    @property
    def limit(self) -> float:
        """Env steps/s over every :meth:`sample`."""
        return self.steps / self.seconds

    def __enter__(self) -> Physics:
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.close()


PAUSE_S = 0.005
"""Idle time before each :meth:`Physics.sample` [s]: OpenMP threads of a torch with more
than one thread spin for a while after its work (and take a core from the rollouts)."""


def collection(rounds: int) -> list[str]:
    """The ``collection`` table: env steps/s of ``collect`` per config and variant, and
    their ratios to the physics limit measured between them."""
    before = os.getloadavg()[0]
    threads = physics_threads()
    variants: dict[str, dict[str, Any]] = {"per env": {"batched": False}}
    for kind, extra in (("batched", {}), ("compiled", {"compiled": True})):
        variants[f"{kind}, 1 thread"] = {"threads": 1, **extra}
        if threads > 1:
            variants[f"{kind}, {threads} threads"] = {"threads": threads, **extra}
    # through LocalCollector (the environments compiled): as training collects, its policy
    # in NumPy, in 1 slice and in 2 (as flat PPO trains), and everything compiled in 2
    sliced = {"training, 1 slice": 1}
    if threads > 1:
        sliced |= {"training, 2 slices": 2, "compiled, 2 slices": 2}
    for v in sliced:
        variants[v] = {"compiled": v.startswith("compiled")}
    rows, limits = [], []
    runs: list[tuple[str, dict[str, Any]]] = [(c, {}) for c in CONFIGS] + [PPO]
    for name, changes in runs:
        base = TrainConfig.from_yaml(ROOT / "examples" / name)
        cfg = TrainConfig.from_dict({**base.to_dict(), **changes})
        factory = make_taskset_factory(cfg)
        vectors = {
            v: TaskVector(factory, cfg.num_envs, **kw)
            for v, kw in variants.items()
            if v not in sliced
        }
        first = next(iter(vectors.values())).sets[0]
        horizon = first.tasks[0].config.max_steps
        collectors = {
            v: LocalCollector(cfg, horizon, compiled=True, slices=n) for v, n in sliced.items()
        }
        torch.manual_seed(0)
        policy = Hierarchy.for_config(cfg, int(first.layout.size), first.max_dof, first.layout)
        new_master = policy.new_master()
        acting = {}  # the NumPy policy (training acts with it), and the compiled one
        for compiled in (False, True):
            master = None
            if cfg.algorithm != "ppo":
                master = NumpyMaster(new_master, compiled=compiled)
            actor = NumpyActor(policy.subs, policy.critic, compiled=compiled)
            acting[compiled] = (actor, [master] * cfg.num_envs)
        tasks = [(i // cfg.envs_per_task) % len(first.tasks) for i in range(cfg.num_envs)]
        speed: dict[str, list[float]] = {v: [] for v in variants}
        for r in range(rounds):
            references: dict[bool, dict[str, np.ndarray]] = {}
            for v, kw in variants.items():
                compiled = bool(kw.get("compiled"))
                actor, masters = acting[compiled]
                start = time.perf_counter()
                if v in collectors:
                    got = collectors[v].collect(tasks, actor, masters, policy.normalizer, r)
                else:
                    got = collect(
                        vectors[v], tasks, range(cfg.num_envs), actor, masters,
                        policy.normalizer, seed=cfg.seed, iteration=r, horizon=horizon,
                        macro=cfg.macro_duration, k=cfg.k, random_subpolicy=cfg.random_subpolicy,
                    )  # fmt: skip
                speed[v].append(cfg.num_envs * horizon / (time.perf_counter() - start))
                reference = references.setdefault(compiled, got)
                for key, value in reference.items():
                    if not np.array_equal(value, got[key]):
                        raise SystemExit(f"{name} {v}: {key} differs within its kind")
            limits.append(physics_limit(threads))
        for vector in vectors.values():
            vector.close()
        for collector in collectors.values():
            collector.close()
        label = f"`{name}`" + (" with `algorithm: ppo`" if changes else "")
        rows.append((label, {v: statistics.median(s) for v, s in speed.items()}))
    limit = statistics.median(limits)
    after = os.getloadavg()[0]
    lines = [
        "## Collection",
        "",
        f"Measured with `python benchmarks/bench_speed.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')} (load average {before:.1f} before, "
        f"{after:.1f} after), {rounds} rounds, interleaved. One "
        "iteration's `collect` (8 environments x 200 steps, policy and masters in NumPy; "
        "`compiled`: the environments' step and the policy as numba kernels, each robot's "
        "episodes whole in one call (`rollout/episodes.py`: MuJoCo's C step called from "
        "the kernel, on the calling thread whatever the batch's threads); `training`: the "
        "collector of a config without `compiled_policy` (`LocalCollector`: the "
        "environments compiled, the policy in NumPy, period by period), in one slice on "
        "every thread or in two slices on threads of their own, one MuJoCo thread each; "
        "`compiled, 2 slices`: everything compiled, whole episodes, in two slices, as the "
        "examples' configs train (`compiled_policy: true`)), "
        "bit-identical arrays in every variant of each kind (the compiled "
        "policy's actions are NumPy's to rounding). Physics limit: `mujoco.rollout` of 16 "
        f"environments of the 4 DoF SCARA, 20 substeps, {threads} thread(s): "
        f"**{limit:,.0f} env steps/s**.",
        "",
        "| config | " + " | ".join(variants) + " |",
        "| --- |" + " ---: |" * len(variants),
    ]
    for label, values in rows:
        cells = [f"{values[v]:,.0f} ({values[v] / limit:.2f})" for v in variants]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "Env steps/s, and in brackets the share of the physics limit.", ""]
    return lines + breakdown()


PARTS = (
    ("physics", "mujoco.batch", "Batch", "step"),
    ("physics", "mujoco", None, "mj_step"),
    ("environments", "modrobot.learning.rollout.numpy_actor", "TaskVector", "step"),
    ("resets", "modrobot.learning.envs.taskset", "TaskSet", "reset"),
    ("sub-policies", "modrobot.learning.rollout.numpy_actor", "NumpyActor", "act_with_noise"),
    ("critic", "modrobot.learning.rollout.numpy_actor", "NumpyActor", "value"),
    ("masters", "modrobot.learning.rollout.numpy_actor", "NumpyMaster", "choose"),
    ("masters", "modrobot.learning.rollout.numpy_actor", "NumpyMaster", "value"),
)
"""(part, module, class or None, function): what :func:`breakdown` times."""


@contextlib.contextmanager
def _timed(spent: dict[str, float]) -> Iterator[None]:
    """Add the CPU time of this thread in each of :data:`PARTS` to ``spent`` [s], each
    call's own: what a timed call inside it took (the physics inside an environment
    step) counts for the inner part only."""
    saved, enclosing = [], []
    for part, module, cls, name in PARTS:
        home = importlib.import_module(module)
        owner = getattr(home, cls) if cls else home
        inner = getattr(owner, name)

        def timed(*args: Any, _inner: Any = inner, _part: str = part, **kw: Any) -> Any:
            start = time.thread_time()
            enclosing.append(_part)
            try:
                return _inner(*args, **kw)
            finally:
                enclosing.pop()
                took = time.thread_time() - start
                spent[_part] += took
                if enclosing:
                    spent[enclosing[-1]] -= took

        saved.append((owner, name, inner))
        setattr(owner, name, timed)
    try:
        yield
    finally:
        for owner, name, inner in reversed(saved):
            setattr(owner, name, inner)


def breakdown() -> list[str]:
    """CPU time per env step of each part of ``collect``, one MuJoCo thread (CPU time of
    the one thread, so that other work on the machine counts less than in wall time),
    per env and batched; beside the physics limit's own, ``mujoco.rollout`` on 1 thread."""
    cfg_rows: list[tuple[str, float, dict[str, float] | None]] = []
    for name, changes in [(c, {}) for c in CONFIGS] + [PPO]:
        base = TrainConfig.from_yaml(ROOT / "examples" / name)
        cfg = TrainConfig.from_dict({**base.to_dict(), **changes})
        for variant, kw in (
            ("per env", {"batched": False}),
            ("batched", {"threads": 1}),
            ("compiled, period by period", {"threads": 1, "compiled": True}),
            ("compiled, whole episodes", {"threads": 1, "compiled": True}),
        ):
            whole = variant.endswith("whole episodes")
            envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs, **kw)
            first = envs.sets[0]
            torch.manual_seed(0)
            policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, first.layout)
            compiled = bool(kw.get("compiled"))
            actor = NumpyActor(policy.subs, policy.critic, compiled=compiled)
            master = None
            if cfg.algorithm != "ppo":
                master = NumpyMaster(policy.new_master(), compiled=compiled)
            tasks = [(i // cfg.envs_per_task) % len(first.tasks) for i in range(cfg.num_envs)]
            horizon = first.tasks[0].config.max_steps
            best: tuple[float, dict[str, float]] | None = None
            for r in range(3):
                spent = dict.fromkeys([p[0] for p in PARTS], 0.0)
                start = time.thread_time()
                with _timed(spent):
                    collect(
                        envs, tasks, range(cfg.num_envs), actor, [master] * cfg.num_envs,
                        policy.normalizer, seed=0, iteration=r, horizon=horizon,
                        macro=cfg.macro_duration, k=cfg.k, random_subpolicy=cfg.random_subpolicy,
                        whole_episodes=whole,
                    )  # fmt: skip
                total = time.thread_time() - start
                if best is None or total < best[0]:
                    best = (total, spent)
            envs.close()
            assert best is not None
            total, spent = best
            steps = cfg.num_envs * horizon
            spent["rest"] = total - sum(spent.values())
            label = f"`{name}`" + (" ppo" if changes else "") + f", {variant}"
            parts_of = None if whole else {k: v / steps for k, v in spent.items()}
            cfg_rows.append((label, total / steps, parts_of))
    raw = physics_cpu()
    parts = ["physics", "environments", "resets", "sub-policies", "critic", "masters", "rest"]
    lines = [
        "CPU time per env step [µs] of `collect`, 1 MuJoCo thread; `mujoco.rollout` on 1 "
        f"thread: **{raw * 1e6:.1f} µs**. Environments: stepping them but the physics "
        "(the task's wrapper, or the batch's NumPy); rest: the normalizer, the noise and "
        "`collect`'s own bookkeeping. Whole episodes are one compiled call per robot, "
        "not split into parts.",
        "",
        "| run | total | " + " | ".join(parts) + " |",
        "| --- |" + " ---: |" * (len(parts) + 1),
    ]
    for label, total, spent in cfg_rows:
        cells = [f"{spent[p] * 1e6:.1f}" if spent else "" for p in parts]
        lines.append(f"| {label} | {total * 1e6:.1f} | " + " | ".join(cells) + " |")
    return lines


def physics_cpu(rounds: int = 20) -> float:
    """CPU seconds per env step of :func:`physics_limit`'s rollouts, on the calling thread."""
    with Physics(1) as physics:
        return physics.run(rounds)[1] / (RAW_ENVS * rounds)


# ---------------------------------------------------------------------- training
SPEED_RUNS: tuple[tuple[str, str, dict[str, Any], float], ...] = (
    ("flat PPO", "mlsh_scara.yaml", {"algorithm": "ppo"}, 0.6),
    ("MLSH", "mlsh_scara.yaml", {}, 0.4),
    ("MLSH, joint by joint", "mlsh_scara_joint.yaml", {}, 0.4),
)
"""(label, config, changes, target ratio to the physics limit)."""


def _config(name: str, **changes: Any) -> TrainConfig:
    base = TrainConfig.from_yaml(ROOT / "examples" / name)
    return TrainConfig.from_dict({**base.to_dict(), "max_minutes": 0.0, **changes})


def _train(cfg: TrainConfig, run: Path) -> dict[str, Any]:
    from modrobot.learning.mlsh.trainer import Trainer

    return Trainer(cfg, run, progress=False, overwrite=True).train()


def throughput(iterations: int, rounds: int, work: Path) -> tuple[list[dict[str, Any]], float]:
    """Training env steps/s of each of :data:`SPEED_RUNS` in the joint phase (``warmup:
    0``: both levels learn, as in 200 of every 220 iterations), each against the physics
    limit measured during it, and that limit over every run.

    The steady state of ``train()``: ``iterations`` iterations (whole periods of the
    config's evaluations) timed from the end of the first one to the start of the last,
    with everything they run (rollouts, both updates, the periodic evaluations and
    checkpoints, metrics), without the run's start (the first iteration builds the MuJoCo
    batches and the evaluator) and its final evaluation, which a run of ``iterations``
    would count ``total_steps / (1,600 iterations)`` times too often. After each timed
    iteration the limit is measured once (:meth:`Physics.sample`, its time left out of
    the run's): the machine's speed moves within seconds, and the two sides of a ratio
    are measured in the same seconds."""
    ratios: dict[str, list[float]] = {label: [] for label, *_ in SPEED_RUNS}
    speeds: dict[str, list[float]] = {label: [] for label, *_ in SPEED_RUNS}
    runs: dict[str, list[dict[str, float]]] = {label: [] for label, *_ in SPEED_RUNS}
    with Physics(physics_threads()) as physics:
        for _ in range(rounds):
            for label, name, changes, _target in SPEED_RUNS:
                cfg = _config(name, **changes, warmup=0, total_steps=(iterations + 2) * 1600)
                before = physics.steps, physics.seconds
                rate, parts, per_iteration = _steady(cfg, work / "throughput", iterations, physics)
                during = (physics.steps - before[0]) / (physics.seconds - before[1])
                speeds[label].append(rate)
                ratios[label].append(rate / during)
                runs[label].append(parts)
        limit = physics.limit
    rows = []
    for label, _name, _changes, target in SPEED_RUNS:
        # each part's median over the runs (the runs' times move with the machine)
        median = {k: statistics.median(p[k] for p in runs[label]) for k in runs[label][0]}
        rows.append(
            {"label": label, "speed": statistics.median(speeds[label]),
             "ratio": statistics.median(ratios[label]), "target": target,
             "low": min(ratios[label]), "high": max(ratios[label]),
             "parts": median, "bound": _bound(median, per_iteration, limit)}
        )  # fmt: skip
    return rows, limit


def _bound(parts: dict[str, float], steps: int, limit: float) -> float:
    """The ratio to the physics limit an iteration of ``steps`` env steps whose updates
    take ``parts`` [ms] reaches at best: its collection at the limit, then its updates
    as they ran (the next collection acts with the updated policy, so they cannot overlap
    without changing what is learnt), everything else free."""
    physics = 1000 * steps / limit
    return physics / (physics + parts["master update"] + parts["sub-policy update"])


def _steady(
    cfg: TrainConfig, run: Path, iterations: int, physics: Physics
) -> tuple[float, dict[str, float], int]:
    """Env steps/s of iterations 2 to ``iterations + 1`` of a run of ``cfg`` (``iterations
    + 2`` long), the milliseconds per iteration of each part of the trainer's profile in
    them (``other``: what the parts leave of the wall time), and the env steps of an
    iteration; ``physics`` samples the limit after each of them, on the run's time (left
    out of it)."""
    from modrobot.learning.mlsh.trainer import Trainer

    marks: list[tuple[float, dict[str, float]]] = []
    aside = 0.0  # the samples' seconds
    trainer: Trainer

    def mark(row: dict[str, Any]) -> None:
        nonlocal aside
        del row
        marks.append((time.perf_counter() - aside, dict(trainer.profile.seconds)))
        if len(marks) <= iterations:
            aside += physics.sample()

    trainer = Trainer(cfg, run, progress=False, overwrite=True, on_iteration=mark)
    trainer.train()
    (t0, s0), (t1, s1) = marks[0], marks[iterations]
    wall = t1 - t0
    parts = {k: 1000 * (s1[k] - s0[k]) / iterations for k in s0 if k != "other"}
    parts["other"] = 1000 * wall / iterations - sum(parts.values())
    steps = cfg.num_envs * trainer.horizon
    return iterations * steps / wall, parts, steps


def time_to_precision(seeds: list[int], work: Path) -> list[dict[str, Any]]:
    """Wall time from starting ``modrobot train examples/mlsh_scara_joint.yaml --seed S``
    (a new process, a new run folder) until its ``metrics.csv`` holds an evaluation with
    every paper task within 1 mm, and within 0.1 mm (the run stops there: ``--stop-at-mm
    0.1``): the file is read every :data:`POLL_S` seconds while the run goes on (its
    writes are atomic)."""
    import subprocess

    from modrobot.learning.mlsh.metrics import read_metrics

    out = []
    for seed in seeds:
        run = work / f"joint_seed{seed}"
        cmd = [
            sys.executable, "-m", "modrobot", "train",
            str(ROOT / "examples" / "mlsh_scara_joint.yaml"), "--out", str(run), "--quiet",
            "--seed", str(seed), "--stop-at-mm", "0.1", "--max-minutes", "3",
        ]  # fmt: skip
        seen: dict[float, tuple[float, int]] = {}  # distance -> (seconds, env steps)
        start = time.perf_counter()
        with subprocess.Popen(cmd, cwd=work, stdout=subprocess.DEVNULL) as proc:
            while True:
                done = proc.poll() is not None
                now = time.perf_counter() - start
                for row in read_metrics(run / "metrics.csv"):  # none before it exists
                    worst = row["eval_worst_mm"]
                    for mm in (1.0, 0.1):
                        if mm not in seen and worst and float(worst) <= mm:
                            seen[mm] = (now, int(row["env_steps"]))
                if done:
                    break
                time.sleep(POLL_S)
        if proc.returncode:
            raise subprocess.CalledProcessError(proc.returncode, cmd)
        (t1, s1), (t01, s01) = (seen.get(mm, (None, None)) for mm in (1.0, 0.1))
        out.append({"seed": seed, "t1": t1, "steps1": s1, "t01": t01, "steps01": s01})
    return out


POLL_S = 0.05
"""How often :func:`time_to_precision` reads a run's metrics [s]."""


def _final_distances(act: Any, cfg: TrainConfig, episodes: int) -> dict[str, float]:
    """Mean final distance of each paper task [mm] over ``episodes`` deterministic
    episodes of ``act(obs, obs_mask, action_mask) -> actions`` (batches of one task's
    episodes), from the starts ``modrobot evaluate`` uses."""
    from modrobot.learning.results.evaluate import LAST_POINTS, one_task_set
    from modrobot.learning.results.report import taskset_of

    ts = taskset_of(cfg)
    out = {}
    for i, name in enumerate(ts.task_names):
        envs = [one_task_set(ts, i) for _ in range(episodes)]
        starts = [
            env.reset(seed=12345 + 1000 * i + e, options={"task": 0}) for e, env in enumerate(envs)
        ]
        obs = np.stack([o for o, _ in starts])
        om = np.stack([info["obs_mask"] for _, info in starts]).astype(np.float32)
        am = np.stack([info["action_mask"] for _, info in starts]).astype(np.float32)
        horizon = envs[0].task.config.max_steps
        ee = np.zeros((episodes, horizon, 3))
        for t in range(horizon):
            actions = act(obs, om, am)
            for e, env in enumerate(envs):
                obs[e], _, _, _, info = env.step(actions[e])
                ee[e, t] = info["ee_position"]
        target = envs[0].task.target
        tails = ee[:, -LAST_POINTS:].mean(1)
        out[name] = 1000 * float(np.mean(np.linalg.norm(tails - target, axis=1)))
    return out


def against_sb3(
    steps: int, episodes: int, work: Path, config: str = "mlsh_scara.yaml", seed: int = 0
) -> dict[str, Any]:
    """Flat PPO from this code (``config`` with ``algorithm: ppo``) and stable-baselines3's
    PPO on the config's environment (the paper's task set), the same budget of env steps,
    one after the other; both evaluated alike (``episodes`` deterministic episodes per
    task). stable-baselines3 runs ``mlsh_scara.yaml``'s settings (8 environments x 200
    steps per update, minibatches of 400, 10 epochs, lr 3e-4 annealed to 3e-5, 64x64 tanh
    networks, observations and rewards normalized): for that config, the same as ours."""
    from stable_baselines3 import PPO as SB3PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from modrobot.learning.mlsh.trainer import make_taskset
    from modrobot.learning.results.report import load_run_numpy

    cfg = _config(config, algorithm="ppo", total_steps=steps, seed=seed, stop_at_mm=0.0)
    flat = _config("mlsh_scara.yaml", algorithm="ppo")  # stable-baselines3's settings
    run = work / "ppo"
    summary = _train(cfg, run)
    ours_speed = summary["profile"]["env_steps"] / summary["profile"]["wall_s"]
    _, policy, _ = load_run_numpy(run, "last")

    def ours(obs: np.ndarray, om: np.ndarray, am: np.ndarray) -> np.ndarray:
        none = [None] * len(obs)
        return policy.act(obs, om, am, none, np.zeros(len(obs), dtype=np.int64), 1)[0]

    def make(i: int) -> Any:
        def env() -> Any:  # the tasks in turn, each environment from its own
            ts = make_taskset(cfg)
            ts.schedule = "cycle"
            ts._cycle = i % len(ts.tasks) - 1
            return ts

        return env

    venv = VecNormalize(DummyVecEnv([make(i) for i in range(flat.num_envs)]), gamma=flat.gamma)
    model = SB3PPO(
        "MlpPolicy", venv, n_steps=200, batch_size=flat.minibatch_size, n_epochs=flat.epochs,
        learning_rate=lambda left: flat.sub_lr_final + (flat.sub_lr - flat.sub_lr_final) * left,
        gamma=flat.gamma, gae_lambda=flat.gae_lambda, clip_range=flat.clip, ent_coef=0.0,
        max_grad_norm=flat.max_grad_norm, seed=seed, device="cpu",
        policy_kwargs={"net_arch": [64, 64], "activation_fn": torch.nn.Tanh},
    )  # fmt: skip
    # a logger of no output: by default each learn() makes a folder in the temp dir
    model.set_logger(Logger(folder=None, output_formats=[]))
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    sb3_speed = steps / (time.perf_counter() - start)
    venv.training = False

    def sb3(obs: np.ndarray, om: np.ndarray, am: np.ndarray) -> np.ndarray:
        del om, am
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    return {
        "steps": steps,
        "ours": ours_speed,
        "sb3": sb3_speed,
        "ours_mm": _final_distances(ours, cfg, episodes),
        "sb3_mm": _final_distances(sb3, cfg, episodes),
    }


def evaluate_wall(repeats: int) -> float:
    """Median wall time of ``modrobot evaluate examples/pretrained --no-plots`` (20
    episodes x 4 tasks), a new process each, start-up included."""
    import subprocess
    import tempfile

    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            run = str(ROOT / "examples" / "pretrained")
            cmd = [sys.executable, "-m", "modrobot", "evaluate", run, "--no-plots", "--out", out]
            start = time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def training(args: argparse.Namespace) -> list[str]:
    """The ``training`` table: the four targets of the learner, measured in one run."""
    import tempfile

    work = Path(tempfile.mkdtemp(prefix="bench_speed_"))
    before = os.getloadavg()[0]
    speed, limit = throughput(args.iterations, args.rounds, work)
    precision = time_to_precision(args.seeds, work)
    sb3 = [against_sb3(args.sb3_steps, args.episodes, work, seed=s) for s in args.seeds]
    evaluate_s = evaluate_wall(3)
    after = os.getloadavg()[0]

    def yes(ok: bool) -> str:
        return "yes" if ok else "no"

    lines = [
        "## Training",
        "",
        f"Measured with `python benchmarks/bench_speed.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')} (load average {before:.1f} before, "
        f"{after:.1f} after), every row in the same run. Training throughput: the "
        f"median of {args.rounds} runs of each config (in brackets the lowest and the "
        f"highest), each timed over {args.iterations} iterations in its steady state (from "
        "the end of its first iteration, whole periods of its evaluations, without its "
        "final evaluation), against the physics limit as above measured during the same "
        "run: once after each of its timed iterations (10 control periods, after 5 ms "
        "idle, on time left out of the run's), so that both sides of the ratio see the "
        "machine as fast; over every run "
        f"**{limit:,.0f} env steps/s**.",
        "",
        "| target | measured | goal | met |",
        "| --- | ---: | ---: | :---: |",
    ]
    for r in speed:
        lines.append(
            f"| training / physics limit, {r['label']} ({r['speed']:,.0f} env steps/s) "
            f"| {r['ratio']:.2f} ({r['low']:.2f}-{r['high']:.2f}) | >= {r['target']} "
            f"| {yes(r['ratio'] >= r['target'])} |"
        )
    seeds = " ".join(map(str, args.seeds))
    for key, mm, goal in (("t1", "1", 20.0), ("t01", "0.1", 40.0)):
        values = [p[key] for p in precision]
        reached = all(v is not None for v in values)
        text = f"{max(values):.1f} s" if reached else "not reached"
        lines.append(
            f"| `modrobot train examples/mlsh_scara_joint.yaml` until every task is within "
            f"{mm} mm, worst of seeds {seeds} | {text} | <= {goal:g} s "
            f"| {yes(reached and max(values) <= goal)} |"
        )
    ratio = statistics.median(r["ours"] / r["sb3"] for r in sb3)
    ours_mm, sb3_mm = (_mean_mm(sb3, key) for key in ("ours_mm", "sb3_mm"))
    lines.append(
        f"| flat PPO / stable-baselines3 PPO, env steps/s, median over seeds {seeds} "
        f"({sb3[0]['steps']:,} steps each; mean final distance over the seeds "
        f"{ours_mm:.2f} / {sb3_mm:.2f} mm) | {ratio:.2f} | >= 2, distance <= "
        f"| {yes(ratio >= 2 and ours_mm <= sb3_mm)} |"
    )
    lines.append(
        "| `modrobot evaluate examples/pretrained --no-plots` (20 episodes x 4 tasks), "
        f"wall, start-up included | {evaluate_s:.2f} s | <= 2 s | {yes(evaluate_s <= 2)} |"
    )
    names = list(speed[0]["parts"])
    lines += [
        "",
        "Where an iteration's time goes in the throughput runs (ms per iteration, the "
        "parts of `modrobot train --profile`, in the timed iterations, each part's "
        "median over the runs of the config), and the best "
        "ratio to the physics limit these updates allow (bound: the collection at the "
        "limit, then the updates, nothing else; the next collection acts with the "
        "updated policy, so the two cannot overlap without changing what is learnt):",
        "",
        "| run | " + " | ".join(names) + " | bound |",
        "| --- |" + " ---: |" * (len(names) + 1),
    ]
    for r in speed:
        cells = " | ".join(f"{r['parts'][n]:.0f}" for n in names)
        lines.append(f"| {r['label']} | {cells} | {r['bound']:.2f} |")
    lines += [
        "",
        "Each seed of `examples/mlsh_scara_joint.yaml`: env steps and wall time until "
        "every task is within the distance:",
        "",
        "| seed | 1 mm, env steps | 1 mm, wall | 0.1 mm, env steps | 0.1 mm, wall |",
        "| ---: | ---: | ---: | ---: | ---: |",
    ]
    for p in precision:
        seed_cells: list[str] = []
        for steps, t in ((p["steps1"], p["t1"]), (p["steps01"], p["t01"])):
            seed_cells += [f"{steps:,}", f"{t:.1f} s"] if t is not None else ["-", "-"]
        lines.append(f"| {p['seed']} | " + " | ".join(seed_cells) + " |")
    lines += [
        "",
        f"Flat PPO against stable-baselines3, each seed: env steps/s and the mean final "
        f"distance over the paper's tasks after {sb3[0]['steps']:,} env steps "
        f"({args.episodes} deterministic episodes per task), this code / stable-baselines3:",
        "",
        "| seed | env steps/s | ratio | mean final distance [mm] |",
        "| ---: | ---: | ---: | ---: |",
    ]
    for seed, r in zip(args.seeds, sb3, strict=True):
        ours_seed, sb3_seed = (_mean_mm([r], k) for k in ("ours_mm", "sb3_mm"))
        lines.append(
            f"| {seed} | {r['ours']:,.0f} / {r['sb3']:,.0f} | {r['ours'] / r['sb3']:.2f} "
            f"| {ours_seed:.2f} / {sb3_seed:.2f} |"
        )
    return lines


def _mean_mm(runs: list[dict[str, Any]], key: str) -> float:
    """The mean final distance [mm] over every task of every run in ``runs``."""
    return float(np.mean([v for r in runs for v in r[key].values()]))


# ---------------------------------------------------------------------- overlap
OVERLAP_RUNS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    (
        "MLSH, joint by joint",
        "mlsh_scara_joint.yaml",
        {
            "total_steps": 48_000,
            "eval_screen_mm": 0.0,
            "eval_every": 2,
            "compiled_policy": False,
            "threads": 1,
        },
    ),
    ("flat PPO", "mlsh_scara.yaml", {"algorithm": "ppo", "total_steps": 96_000, "eval_every": 5}),
)
"""(label, config, changes): the runs of :func:`overlap_curves`. Every periodic
evaluation is full (``eval_screen_mm: 0``): screened ones leave rows empty, at other
iterations in each run, and the curves are read at the same env steps. The joint-by-joint
config runs as it did until 2026-12-24 (evaluated every 2 iterations, for points as
close; acting in NumPy, on 1 torch thread), as the section was measured."""


def overlap_curves(seeds: list[int], work: Path) -> list[str]:
    """The ``overlap`` section: learning curves (worst task's distance at each periodic
    evaluation) over ``seeds``, with and without ``overlap_collect``, the same budget of
    env steps, each pair one after the other; and their wall times."""
    import csv

    before = os.getloadavg()[0]
    start_all = time.perf_counter()
    curves: dict[tuple[str, bool], list[list[float]]] = {}
    walls: dict[tuple[str, bool], list[float]] = {}
    steps: dict[str, list[int]] = {}
    for label, name, changes in OVERLAP_RUNS:
        for seed in seeds:
            for overlap in (False, True):
                cfg = _config(name, **changes, seed=seed, overlap_collect=overlap)
                run = work / "overlap"
                summary = _train(cfg, run)
                with (run / "metrics.csv").open(newline="") as f:
                    rows = [r for r in csv.DictReader(f) if r["eval_worst_mm"]]
                at = [int(r["env_steps"]) for r in rows]
                if steps.setdefault(label, at) != at:  # read at the same steps, or wrong
                    raise RuntimeError(f"{label}: evaluated at other env steps in seed {seed}")
                curve = [float(r["eval_worst_mm"]) for r in rows]
                curves.setdefault((label, overlap), []).append(curve)
                walls.setdefault((label, overlap), []).append(float(summary["wall_s"]))
    minutes = (time.perf_counter() - start_all) / 60
    after = os.getloadavg()[0]
    seed_text = ", ".join(map(str, seeds))
    lines = [
        "## Collection beside the update",
        "",
        "Measured with `python benchmarks/bench_speed.py --only overlap --markdown "
        f"docs/benchmarks.md` on {machine()}, {time.strftime('%Y-%m-%d')} ({minutes:.1f} "
        f"min, load average {before:.1f} before, {after:.1f} after). Worst task's distance "
        "[mm] at the periodic evaluations, the median over seeds "
        f"{seed_text} (in brackets the worst seed), without and with `overlap_collect` "
        "(each batch collected during the previous update, by the policy one update "
        "old); the same env steps; wall time of each run (median):",
        "",
    ]
    for label, _name, _changes in OVERLAP_RUNS:
        keep = [i for i in range(len(steps[label])) if i % 2 == 1 or i == len(steps[label]) - 1]
        lines += [
            f"{label}:",
            "",
            "| env steps | " + " | ".join(f"{steps[label][i]:,}" for i in keep) + " | wall |",
            "| --- |" + " ---: |" * (len(keep) + 1),
        ]
        for overlap in (False, True):
            runs = curves[(label, overlap)]
            cells = []
            for i in keep:
                values = [c[i] for c in runs]
                cells.append(f"{statistics.median(values):.3g} ({max(values):.3g})")
            wall = statistics.median(walls[(label, overlap)])
            lines.append(
                f"| {'with' if overlap else 'without'} | "
                + " | ".join(cells)
                + f" | {wall:.1f} s |"
            )
        lines.append("")
    return lines


# ---------------------------------------------------------------------- main
def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument(
        "--only",
        choices=["collection", "training", "overlap"],
        help="run one section (default: collection and training; overlap only when named)",
    )
    parser.add_argument(
        "--iterations", type=int, default=20, help="training: timed iterations per run"
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--sb3-steps", type=int, default=160_000)
    parser.add_argument("--episodes", type=int, default=20, help="final distances")
    args = parser.parse_args()
    if args.only in (None, "training") and importlib.util.find_spec("stable_baselines3") is None:
        raise SystemExit(
            "bench_speed: the training section compares with stable-baselines3, which is "
            'not installed (pip install -e ".[bench]")'
        )
    sections = []
    if args.only in (None, "collection"):
        sections.append(("collection", collection(args.rounds)))
    if args.only in (None, "training"):
        sections.append(("training", training(args)))
    if args.only == "overlap":
        import tempfile

        work = Path(tempfile.mkdtemp(prefix="bench_speed_"))
        sections.append(("overlap", overlap_curves(args.seeds, work)))
    for name, lines in sections:
        print("\n".join(lines))
        if args.markdown:
            write_section(args.markdown, name, "\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
