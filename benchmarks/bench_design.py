"""Design search, measured on a suite of tasks in one run.

The suite (:func:`suite`): at least 20 reaching tasks of 1 to 6 goals, with and without
obstacles and orientation, over generic, HEBI and SCARA inventories, small (enumerable)
and large. Goals are made reachable by construction: the tool poses of a random design of
the inventory (of at least 2 DoF on a small task, 4 on a large one) at random joint
values, so every task has a feasible design; an obstacle is a ball beside the way to the
farthest goal.

Measured:

- small tasks: the exhaustive enumeration's optimum (``method="enumerate"``) against what
  ``auto`` returns (the enumeration itself) and against the heuristic (beam + CMA-ES,
  ``method="beam"``) with half the enumeration's evaluations;
- large tasks: the heuristic within a budget, against random search with the same number
  of evaluations, and against the enumeration's optimum where it is still computed here
  (``--offline N``: spaces of at most N candidates); evaluations used / space size;
- candidates evaluated per second for 6-module arms, with 1 and 2 workers.

Run: ``python benchmarks/bench_design.py [--markdown docs/benchmarks.md] [--quick]``;
``--speed`` measures the speed alone (and with ``--markdown`` replaces only the section's
speed line).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine, write_section

from modrobot.design import search
from modrobot.design.candidate import Candidate
from modrobot.design.search import BATCH
from modrobot.design.space import Space
from modrobot.design.task import DesignTask, parse_task


# ----------------------------------------------------------------------------- the suite
def generic(joints: int, links: int, lengths: Any, axes: int) -> list[Any]:
    """A generic inventory: a pedestal, ``joints`` revolute modules (z, y[, x] axes),
    ``links`` tubes of the given lengths (a list: a choice; (lo, hi, step): a range), a
    tool flange."""
    choice = [[0, 0, 1], [0, 1, 0], [1, 0, 0]][:axes]
    length = (
        {"choice": lengths}
        if isinstance(lengths, list)
        else {"range": list(lengths[:2]), "step": lengths[2]}
    )
    return [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "count": joints, "params": {"axis": {"choice": choice}}},
        {"module": "link", "count": links, "params": {"length": length}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ]


def hebi(actuators: int, links: int, extensions: list[float]) -> list[Any]:
    """A HEBI X5 inventory: actuators, links of the given extensions, brackets."""
    return [
        "hebi_base",
        {"module": "hebi_x5_9", "count": actuators},
        {"module": "hebi_x5_1", "count": 1},
        {"module": "hebi_x5_light_bracket", "params": {"mount": {"choice": ["left", "right"]}}},
        {"module": "hebi_x5_link", "count": links, "params": {"extension": {"choice": extensions}}},
        "hebi_end_effector",
    ]


def scara(joints: int, yaws: list[float]) -> list[Any]:
    """SCARA joint modules at the given yaws."""
    return [
        "scara_base",
        {"module": "scara_joint", "count": joints, "params": {"yaw": {"choice": yaws}}},
        "scara_ee",
    ]


SPECS: list[tuple[str, str, list[Any], int, bool, bool]] = [
    # name, size class, inventory, goals, obstacle, orientation
    ("g2_1", "small", generic(2, 1, [0.2, 0.3], 2), 1, False, False),
    ("g2_2", "small", generic(2, 2, [0.15, 0.3], 2), 2, False, False),
    ("g3_1", "small", generic(3, 1, [0.2, 0.3], 2), 1, False, False),
    ("g3_3", "small", generic(3, 2, [0.2, 0.3], 2), 3, False, False),
    ("g3_2o", "small", generic(3, 2, [0.2, 0.3], 2), 2, True, False),
    ("g3_1r", "small", generic(3, 1, [0.2, 0.3], 3), 1, False, True),
    ("g3_4", "small", generic(3, 2, (0.15, 0.35, 0.1), 2), 4, False, False),
    ("h2_1", "small", hebi(2, 1, [0.2, 0.3]), 1, False, False),
    ("h2_2", "small", hebi(2, 2, [0.2, 0.3]), 2, False, False),
    ("s3_2", "small", scara(3, [0.0, 1.57]), 2, False, False),
    ("s4_3", "small", scara(4, [0.0, 1.57]), 3, False, False),
    ("s4_6", "small", scara(4, [0.0, 0.785, 1.57]), 6, False, False),
    ("g5_2", "large", generic(5, 3, [0.1, 0.2, 0.3], 3), 2, False, False),
    ("g5_3o", "large", generic(5, 3, [0.1, 0.2, 0.3], 3), 3, True, False),
    ("g6_4", "large", generic(6, 3, (0.1, 0.4, 0.05), 3), 4, False, False),
    ("g6_2r", "large", generic(6, 3, [0.1, 0.2, 0.3, 0.4], 3), 2, False, True),
    ("g6_6", "large", generic(6, 3, (0.1, 0.4, 0.05), 3), 6, False, False),
    ("g6_3or", "large", generic(6, 3, [0.1, 0.2, 0.3], 3), 3, True, True),
    ("h4_3", "large", hebi(4, 3, [0.15, 0.25, 0.35]), 3, False, False),
    ("h4_5", "large", hebi(4, 3, [0.15, 0.25, 0.35]), 5, False, False),
    ("s6_4", "large", scara(6, [0.0, 0.785, 1.57, 2.355]), 4, False, False),
    ("s6_6", "large", scara(6, [0.0, 0.785, 1.57, 2.355]), 6, False, False),
]


def make_task(spec: tuple[str, str, list[Any], int, bool, bool], seed: int) -> DesignTask:
    """The task of ``spec``: goals at tool poses of a random design of its inventory
    (of at least 2 DoF for a small task, 4 for a large one)."""
    from modrobot.design.fastkin import FastChain

    name, size_class, inventory, goals, obstacle, oriented = spec
    rng = np.random.default_rng([seed, len(name), goals])
    draft = parse_task({"name": name, "inventory": inventory, "goals": [[0.2, 0.0, 0.2]]})
    space = Space(draft)
    least = 2 if size_class == "small" else 4  # the design the goals come from: its DoF
    for _ in range(2000):
        cand = space.random(rng)
        if cand is None or space.dof(cand.parts) < least:
            continue
        chain = FastChain.of(cand)
        lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
        hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
        poses = [chain.fk(rng.uniform(lo, hi)) for _ in range(goals)]
        if all(p[2, 3] > 0.05 for p in poses):
            break
    data: dict[str, Any] = {
        "name": name,
        "inventory": inventory,
        "goals": [],
        "constraints": {"collisions": obstacle, "min_dof": 1, "max_dof": 6},
        "objective": {"mass": 1.0, "modules": 0.02},
    }
    for pose in poses:
        goal: dict[str, Any] = {"position": [round(float(v), 6) for v in pose[:3, 3]]}
        if oriented:
            goal["rpy"] = _rpy(pose[:3, :3])
            goal["angle_tolerance"] = 0.02
        goal["tolerance"] = 0.002
        data["goals"].append(goal)
    if obstacle:  # a ball clear of every goal, half-way out towards the farthest one
        far = max(poses, key=lambda p: float(np.linalg.norm(p[:3, 3])))[:3, 3]
        side = np.cross(far, [0.0, 0.0, 1.0])
        side = side / (np.linalg.norm(side) or 1.0)
        centre = 0.5 * far + 0.25 * side
        data["obstacles"] = [
            {"shape": "sphere", "size": 0.05, "position": [float(v) for v in centre]}
        ]
    return parse_task(data)


def _rpy(rot: np.ndarray) -> list[float]:
    pitch = float(np.arcsin(-np.clip(rot[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(rot[2, 1], rot[2, 2]))
    yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    return [round(roll, 9), round(pitch, 9), round(yaw, 9)]


def suite(seed: int = 0) -> list[tuple[str, DesignTask]]:
    """The benchmark's tasks, with their size class (``small`` or ``large``)."""
    return [(spec[1], make_task(spec, seed)) for spec in SPECS]


# ----------------------------------------------------------------------------- measures
ARM6: tuple[str, str, list[Any], int, bool, bool] = (
    "arm6",
    "small",  # goals from a design of at least 2 DoF
    [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {
            "module": "revolute",
            "count": 3,
            "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0], [1, 0, 0]]}},
        },
        {"module": "link", "params": {"length": {"range": [0.1, 0.4], "step": 0.025}}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ],
    3,
    True,
    False,
)
"""The speed task: 6-module arms (pedestal, 3 joints, a tube, the tool), 3 goals, an
obstacle, collisions and torques checked."""


def throughput(workers: int, budget: int, seed: int = 0) -> dict[str, Any]:
    """Candidates evaluated per second through the search itself, on the 6-module arms
    of :data:`ARM6` (every candidate: kinematics, IK at every goal, collisions, torques),
    with ``workers`` processes: the enumeration and the heuristic (beam levels, local
    search, CMA-ES generations), each in batches split among the workers."""
    task = make_task(ARM6, seed)
    task = parse_task(
        {
            "name": "arm6",
            "inventory": ARM6[2],
            "goals": [{"position": list(g.position), "tolerance": g.tolerance} for g in task.goals],
            "obstacles": [
                {"shape": o.shape, "size": list(o.size), "position": o.pose[:3, 3].tolist()}
                for o in task.obstacles
            ],
            "constraints": {
                "collisions": True,
                "min_dof": 3,
                "max_modules": 6,
                "torque_margin": 1.5,
            },
            "objective": {"mass": 1.0, "modules": 0.02},
        }
    )
    out: dict[str, Any] = {"space": Space(task).size()}
    for method in ("enumerate", "beam"):
        result = search(task, method=method, budget=budget, seed=seed, workers=workers)
        out[method] = {
            "evaluations": result.evaluations,
            "batches": result.batches,
            "per_second": result.rate,
            "per_cpu_second": result.evaluations / max(result.evaluating_cpu, 1e-9),
            "elapsed": result.elapsed,
            "best": _score(result),
        }
    return out


def baseline(seed: int = 0) -> dict[str, float]:
    """The full build's kinematics of 6-module arms (xacro, URDF, Pinocchio; no checks)
    per CPU second, in this run: the ratio's denominator."""
    from modrobot.design.evaluate import full_build_rate

    task = make_task(ARM6, seed)
    space = Space(task)
    rng = np.random.default_rng(seed)
    cands: list[Candidate] = []
    while len(cands) < 10:
        c = space.random(rng)
        if c is not None and len(c.parts) == 6:
            cands.append(c)
    return full_build_rate(cands, limit=10)


def measure(
    quick: bool, offline: int, budget: int, seed: int, speed_only: bool = False
) -> dict[str, Any]:
    from modrobot.design.evaluate import warm

    loaded = warm()  # the compiled kernels (compiled afresh the first time after install)
    rows: list[dict[str, Any]] = []
    for size_class, task in [] if speed_only else suite(seed):
        size = Space(task).size()
        row: dict[str, Any] = {
            "task": task.name,
            "class": size_class,
            "size": size,
            "goals": len(task.goals),
            "obstacles": len(task.obstacles),
            "oriented": any(g.rotation is not None for g in task.goals),
        }
        exact = None
        if size_class == "small" or size <= offline:
            exact = search(task, method="enumerate", seed=seed)
            row["enum_best"] = _score(exact)
            row["enum_evals"] = exact.evaluations
        if size_class == "small":
            auto = search(task, seed=seed)
            row["auto_best"] = _score(auto)
            heur_budget = max(20, exact.evaluations // 2) if exact else budget
        else:
            heur_budget = budget
        if quick and size_class == "large" and size > offline:
            heur_budget = min(heur_budget, 300)
        heur = search(task, method="beam", budget=heur_budget, seed=seed)
        rand = search(task, method="random", budget=max(heur.evaluations, 1), seed=seed)
        row.update(
            beam_best=_score(heur),
            beam_evals=heur.evaluations,
            beam_needed=heur.found_at,
            random_best=_score(rand),
            random_evals=rand.evaluations,
            beam_time=heur.elapsed,
        )
        rows.append(row)
        print(_line(row), flush=True)
    before = os.getloadavg()[0]
    rates = {w: throughput(w, 400 if quick else 1200, seed) for w in (1, 2)}
    for w, rate in rates.items():
        print(f"{w} worker(s): {rate}", flush=True)
    load = f"{before:.1f} before the speed runs, {os.getloadavg()[0]:.1f} after"
    return {
        "rows": rows,
        "rates": rates,
        "full_build": baseline(seed),
        "load": load,
        "kernels_s": loaded,
    }


def _score(result: Any) -> tuple[bool, float]:
    """(feasible, objective) of a result's best design."""
    if not result.best:
        return (False, float("inf"))
    ev = result.best[0]
    return (bool(ev.feasible), float(ev.objective))


def _same(a: tuple[bool, float] | None, b: tuple[bool, float] | None) -> bool:
    return a is not None and b is not None and a[0] == b[0] and abs(a[1] - b[1]) <= 1e-9


def _at_least_as_good(a: tuple[bool, float], b: tuple[bool, float]) -> bool:
    return (a[0] and not b[0]) or (a[0] == b[0] and a[1] <= b[1] + 1e-9)


def _line(row: dict[str, Any]) -> str:
    def show(s: tuple[bool, float] | None) -> str:
        if s is None:
            return "-"
        return f"{s[1]:.4f}" if s[0] else "infeasible"

    return (
        f"{row['task']:<8} {row['class']:<5} size {row['size']:>12,}  "
        f"enum {show(row.get('enum_best')):>10}  beam {show(row['beam_best']):>10} "
        f"({row['beam_evals']:,} evals)  random {show(row['random_best']):>10}"
    )


def markdown(data: dict[str, Any], seconds: float) -> str:
    rows = data["rows"]
    small = [r for r in rows if r["class"] == "small"]
    large = [r for r in rows if r["class"] == "large"]
    auto_ok = sum(_same(r.get("auto_best"), r.get("enum_best")) for r in small)
    beam_ok = sum(_same(r["beam_best"], r.get("enum_best")) for r in small)
    offline = [r for r in large if "enum_best" in r]
    large_ok = sum(_same(r["beam_best"], r["enum_best"]) for r in offline)
    vs_random = sum(_at_least_as_good(r["beam_best"], r["random_best"]) for r in large)
    strictly = sum(
        _at_least_as_good(r["beam_best"], r["random_best"])
        and not _same(r["beam_best"], r["random_best"])
        for r in large
    )
    fractions = [r["beam_evals"] / r["size"] for r in large if r["size"]]
    needed = [r["beam_needed"] / r["size"] for r in large if r["size"]]
    lines = [
        "## Design search",
        "",
        f"`python benchmarks/bench_design.py`, {machine()}, {seconds / 60:.1f} min. "
        f"{len(rows)} tasks ({len(small)} small, {len(large)} large): 1-6 goals, "
        f"{sum(r['obstacles'] > 0 for r in rows)} with an obstacle, "
        f"{sum(r['oriented'] for r in rows)} with orientation; goals at tool poses of a "
        "random design of the inventory (feasible by construction).",
        "",
        f"- Small tasks: `auto` returns the enumeration's optimum on {auto_ok}/{len(small)} "
        f'({100 * auto_ok / max(len(small), 1):.0f} %); the heuristic alone (`method="beam"`, '
        f"half the enumeration's evaluations) on {beam_ok}/{len(small)}.",
        f"- Large tasks: the heuristic's best equals the enumeration's optimum on "
        f"{large_ok}/{len(offline)} computed here; it is at least as good as random search "
        f"with the same evaluations on {vs_random}/{len(large)} (better on {strictly}).",
        "- Evaluations against exhaustive enumeration, large tasks: the budget spent is a "
        f"median {100 * statistics.median(fractions):.3g} % of the space (largest "
        f"{100 * max(fractions):.3g} %); a design as good as the best (its objective "
        f"within 1e-9) was first found after a median "
        f"{100 * statistics.median(needed):.3g} % (largest {100 * max(needed):.3g} %)."
        if fractions
        else "",
        *speed_lines(data),
        "",
        "| task | class | goals | space | enum best | beam best | beam evals | found at | "
        "random best |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]

    def show(s: tuple[bool, float] | None) -> str:
        if s is None:
            return "-"
        return f"{s[1]:.4f}" if s[0] else "none"

    for r in rows:
        lines.append(
            f"| {r['task']} | {r['class']} | {r['goals']} | {r['size']:,} | "
            f"{show(r.get('enum_best'))} | {show(r['beam_best'])} | {r['beam_evals']:,} | "
            f"{r['beam_needed']:,} | {show(r['random_best'])} |"
        )
    return "\n".join(line for line in lines if line is not None) + "\n"


def speed_lines(data: dict[str, Any]) -> list[str]:
    """The speed part of the section: candidates per second through the search."""
    rates, full = data["rates"], data["full_build"]["per_cpu_second"]
    one, two = rates[1], rates[2]

    def cell(r: dict[str, Any]) -> str:
        return f"{r['per_second']:,.0f}/s ({r['per_cpu_second']:,.0f} per CPU second)"

    return [
        f"- Candidates evaluated per second through the search, 6-module arms (`arm6`: "
        f"pedestal, 3 joints, a tube, the tool; {one['space']:,} candidates; 3 goals, an "
        "obstacle; kinematics, IK at every goal, collisions and torques), in batches of "
        f"{BATCH} per worker (this process one of them): enumeration "
        f"{cell(one['enumerate'])} with 1 "
        f"worker, {cell(two['enumerate'])} with 2; heuristic (beam levels, local search, "
        f"CMA-ES generations) {cell(one['beam'])} with 1, {cell(two['beam'])} with 2. "
        f"The full build's kinematics alone (xacro, URDF, Pinocchio; no IK, no checks): "
        f"{full:,.0f} per CPU second, so the search evaluates "
        f"{one['enumerate']['per_cpu_second'] / full:,.0f}x (enumeration) and "
        f"{one['beam']['per_cpu_second'] / full:,.0f}x (heuristic) as many candidates per "
        "CPU second as the full build makes models (Timor-python generates a 4-joint model "
        "in 15-22 ms, about 50/s, before any check). Wall-clock rates depend on what else "
        f"runs on the machine (1-minute load average {data.get('load', '?')}); per CPU "
        "second they depend less. The evaluation's compiled kernels were loaded before the "
        f"runs, in {data.get('kernels_s', 0.0):.1f} s (the first run after install compiles "
        "them, about 25 s).",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    parser.add_argument("--quick", action="store_true", help="smaller budgets")
    parser.add_argument("--budget", type=int, default=1500, help="heuristic budget, large tasks")
    parser.add_argument(
        "--offline", type=int, default=20_000, help="enumerate large spaces up to this size"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--speed", action="store_true", help="the speed measures only")
    args = parser.parse_args()
    start = time.perf_counter()
    data = measure(args.quick, args.offline, args.budget, args.seed, args.speed)
    if args.speed:  # the speed line alone, in place of the section's (the rest kept)
        text = "\n".join(speed_lines(data))
        print(text)
        if args.markdown:
            replace_speed(args.markdown, text)
        return
    text = markdown(data, time.perf_counter() - start)
    print(text)
    if args.markdown:
        write_section(args.markdown, "bench-design", text)


SPEED = "- Candidates evaluated per second through the search"
"""How the section's speed line starts (:func:`speed_lines`)."""


def replace_speed(path: Path, line: str) -> None:
    """The design section's speed line of ``path`` replaced by ``line`` (the other
    measures, from a full run, kept).

    Raises:
        SystemExit: The file has no design section with a speed line (run the full
            benchmark first).
    """
    text = path.read_text(encoding="utf-8")
    start, end = text.find("<!-- bench-design -->"), text.find("<!-- /bench-design -->")
    lines = text[start:end].split("\n")
    at = [i for i, old in enumerate(lines) if old.startswith(SPEED)]
    if start < 0 or end < 0 or len(at) != 1:
        raise SystemExit(f"{path}: no design section with one speed line; run the full benchmark")
    lines[at[0]] = line
    path.write_text(text[:start] + "\n".join(lines) + text[end:], encoding="utf-8")


if __name__ == "__main__":
    main()
