"""Environment speed, side by side with raw MuJoCo in one run.

- ``ReachTask.step`` against ``mujoco.mj_step(model, data, nstep=substeps)`` on the same
  model (target: ratio >= 0.7, i.e. the environment's overhead <= 30 %);
- the cost of switching a ``TaskSet`` to another configuration at reset;
- vector environments: steps/s with 1 and 2 worker processes (``AsyncVectorEnv``).

Run: ``python benchmarks/bench_env.py [--markdown docs/benchmarks.md]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import best_of, machine, write_section

from modrobot.learning import ReachTask, TaskSet

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "tasks" / "scara_paper.yaml"


def step_ratio(spec: Path) -> tuple[float, float]:
    env = ReachTask(spec)
    env.reset(seed=0)
    m, d = env.model, env.data
    n = env.config.substeps
    a = np.random.default_rng(0).uniform(-1, 1, env.dof).astype(np.float32)
    raw, wrapped = [], []
    for _ in range(5):  # interleaved, so that load on the machine hits both alike
        raw.append(best_of(lambda: mujoco.mj_step(m, d, nstep=n), repeat=3, number=300))
        wrapped.append(best_of(lambda: env.step(a), repeat=3, number=300))
    return float(np.median(raw)), float(np.median(wrapped))


def switching() -> tuple[float, float]:
    ts = TaskSet.from_yaml(PAPER, schedule="fixed")
    ts.reset(seed=0, options={"task": 0})
    same = best_of(lambda: ts.reset(options={"task": 0}), number=200)
    flip = iter(range(10**9))
    other = best_of(lambda: ts.reset(options={"task": 2 * (next(flip) % 2)}), number=200)
    return same, other


def vector(workers: int, steps: int = 400) -> float:
    def make() -> TaskSet:
        return TaskSet.from_yaml(PAPER)

    venv = gym.vector.AsyncVectorEnv([make] * workers, context="fork")
    try:
        venv.reset(seed=0)
        actions = np.zeros((workers, *venv.single_action_space.shape), dtype=np.float32)
        for _ in range(20):
            venv.step(actions)
        start = time.perf_counter()
        for _ in range(steps):
            venv.step(actions)
        return workers * steps / (time.perf_counter() - start)
    finally:
        venv.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    args = parser.parse_args()
    lines = [
        "## Environments",
        "",
        f"Measured with `python benchmarks/bench_env.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')}. One control step = 20 physics steps "
        "(0.04 s).",
        "",
        "| robot | raw `mj_step` x 20 | `ReachTask.step` | env steps/s | ratio (target >= 0.7) |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name in ("scara_3dof", "scara_4dof", "arm_6dof"):
        raw, env = step_ratio(ROOT / "examples" / f"{name}.yaml")
        print(f"{name}: raw {raw * 1e6:.1f} µs, env {env * 1e6:.1f} µs, ratio {raw / env:.2f}")
        lines.append(
            f"| {name} | {raw * 1e6:.1f} µs | {env * 1e6:.1f} µs | {1 / env:,.0f} | "
            f"{raw / env:.2f} |"
        )
    same, other = switching()
    print(f"TaskSet reset: same task {same * 1e6:.0f} µs, switching {other * 1e6:.0f} µs")
    one, two = vector(1), vector(2)
    print(f"AsyncVectorEnv: 1 worker {one:,.0f} steps/s, 2 workers {two:,.0f} steps/s")
    lines += [
        "",
        f"`TaskSet` reset on the paper's tasks: {same * 1e6:.0f} µs staying on a task, "
        f"{other * 1e6:.0f} µs switching between the 3 DoF and 4 DoF configurations (each "
        "configuration keeps its own compiled model, so switching costs no compilation).",
        "",
        "| vector env (paper task set) | env steps/s | speed-up |",
        "| --- | ---: | ---: |",
        f"| `AsyncVectorEnv`, 1 worker | {one:,.0f} | 1.00 |",
        f"| `AsyncVectorEnv`, 2 workers | {two:,.0f} | {two / one:.2f} |",
    ]
    if args.markdown:
        write_section(args.markdown, "bench-env", "\n".join(lines))
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
