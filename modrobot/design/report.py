"""What ``modrobot design`` writes: the best designs as specs, their IK solutions, a report
and pictures.

The output folder is written whole through :mod:`modrobot._marked` (marker
:data:`MARKER`), as builds and imports are: it is replaced only when it is empty or an
earlier design output. It holds:

- ``design_1.yaml`` ... ``design_N.yaml``: the best designs as specs, best first (each
  one builds: ``modrobot build design_1.yaml``);
- ``design_K.ik.json``: per goal, the joint values that reach it (``null`` if not) and
  the position error;
- ``report.json`` and ``report.md``: the search (method, evaluations, exact or not) and,
  per design, every constraint's margin; when nothing is feasible, the tightest
  constraint;
- ``design_1_goal_I.png``: the best design at each goal, the goal marked (a green ball),
  the obstacles drawn (red);
- ``tasks.yaml`` and ``train.yaml``: a task set of the best design at its goals and a
  PPO config over it (``modrobot train train.yaml``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._files import write_atomic
from .._marked import FolderKind
from ..errors import DesignError, RenderError
from ..modules.parameters import show_value

if TYPE_CHECKING:
    from ..assembly.assembly import Assembly
    from ..modules.catalog import Catalog
    from .evaluate import Evaluation
    from .search import SearchResult

MARKER = ".modrobot-design.json"
"""Marker of a folder ``modrobot design`` wrote (see :mod:`modrobot._marked`)."""

DESIGN_FOLDER = FolderKind(
    MARKER,
    "modrobot-design",
    "design",
    writes=("design_*", "report.json", "report.md", "tasks.yaml", "train.yaml"),
)
"""Design output folders: none is replaced without its marker."""

TRAIN_ENV = {
    "substeps": 20,
    "action_mode": "delta",
    "max_delta": 0.05,
    "max_steps": 200,
    "init": "random",
    "init_range": 0.5,
    "success_threshold": 0.01,
}
"""Environment of the task set written for training: 0.04 s control period, bounded
increments of the joint targets, 8 s episodes from random states near home."""

MARKER_SIZE = 0.02
"""Radius of the goal marker in the pictures [m]."""


def robot_name(task_name: str, rank: int) -> str:
    """The spec name of the design ranked ``rank`` (from 1): an identifier."""
    base = re.sub(r"\W", "_", task_name, flags=re.ASCII).strip("_") or "design"
    if base[0].isdigit():
        base = f"design_{base}"
    return f"{base}_{rank}"


def goal_in_base(result: SearchResult, index: int) -> np.ndarray:
    """Goal ``index`` in the robot's base frame (the task's goals are in the world)."""
    goal = np.append(np.asarray(result.task.goals[index].position, dtype=float), 1.0)
    local: np.ndarray = np.linalg.inv(result.task.base) @ goal
    return local[:3]


def write_report(
    result: SearchResult,
    out_dir: str | Path,
    *,
    catalog: Catalog | None = None,
    pictures: bool = True,
) -> dict[str, Any]:
    """Write the output folder of ``result`` (see the module docstring).

    Returns:
        ``{"out": folder, "files": [names], "warnings": [text], "json": report}``.

    Raises:
        DesignError: The folder cannot be written, or is not empty and not a design
            output; or a design does not build (a fault: the search checks chains).
    """
    out = Path(out_dir)
    builds = [
        ev.candidate.assembly(robot_name(result.task.name, k + 1), catalog)
        for k, ev in enumerate(result.best)
    ]
    warnings: list[str] = []

    def refuse(problem: str) -> DesignError:
        return DesignError(problem)

    with DESIGN_FOLDER.replacing(out, refuse) as tmp:
        files = _write(result, builds, tmp, pictures, warnings)
        data = report_json(result, builds, files)
        write_atomic(tmp / "report.json", json.dumps(data, indent=2) + "\n")
        write_atomic(tmp / "report.md", report_markdown(data))
        files += ["report.json", "report.md"]
    return {"out": out, "files": files, "warnings": warnings, "json": data}


def _write(
    result: SearchResult,
    builds: list[Assembly],
    tmp: Path,
    pictures: bool,
    warnings: list[str],
) -> list[str]:
    import yaml

    files: list[str] = []
    for k, (ev, asm) in enumerate(zip(result.best, builds, strict=True)):
        stem = f"design_{k + 1}"
        state = "feasible" if ev.feasible else f"infeasible ({ev.tightest})"
        lines = [
            f"# Found by modrobot design for task {result.task.name!r} (seed {result.seed}).",
            f"name: {asm.name}",
            f"description: {json.dumps(f'Design {k + 1} of task {result.task.name}: {state}')}",
            "modules:",
        ]
        for item in ev.candidate.to_spec(asm.name)["modules"]:
            flow = yaml.safe_dump(item, default_flow_style=True, sort_keys=False, width=10**6)
            lines.append(f"  - {flow.strip()}")
        header, body = "", "\n".join(lines) + "\n"
        write_atomic(tmp / f"{stem}.yaml", header + body)
        write_atomic(tmp / f"{stem}.ik.json", json.dumps(ik_json(result, ev, asm), indent=2) + "\n")
        files += [f"{stem}.yaml", f"{stem}.ik.json"]
    if result.best and result.best[0].feasible:
        files += _training(result, builds[0], tmp)
    if pictures and result.best:
        try:
            files += _pictures(result, result.best[0], builds[0], tmp)
        except RenderError as e:
            warnings.append(f"no pictures: {e}")
    return files


def ik_json(result: SearchResult, ev: Evaluation, asm: Assembly) -> dict[str, Any]:
    """Per goal: the joint values that reach it (``None`` if none found) and the error."""
    goals = []
    for i, goal in enumerate(result.task.goals):
        q = ev.q[i] if i < len(ev.q) else None
        err = ev.errors[i] if i < len(ev.errors) else None
        goals.append(
            {
                "goal": i,
                "position": list(goal.position),
                "reached": bool(q is not None and float(ev.margins.get(f"reach[{i}]", -1.0)) >= 0),
                "q": None if q is None else [float(v) for v in np.asarray(q)],
                "error_m": None if err is None else float(err),
            }
        )
    return {"robot": asm.name, "joints": list(asm.joint_names), "goals": goals}


def _training(result: SearchResult, asm: Assembly, tmp: Path) -> list[str]:
    """A task set of the best design at each goal, and a PPO config over it."""
    import yaml

    tasks = {
        "name": f"{asm.name}_goals",
        "description": f"The best design of task {result.task.name!r} at each of its goals "
        "(base frame, metres).",
        "env": dict(TRAIN_ENV),
        "tasks": [
            {
                "name": f"goal_{i}",
                "robot": "design_1.yaml",
                "target": [round(float(v), 9) for v in goal_in_base(result, i)],
            }
            for i in range(len(result.task.goals))
        ],
    }
    lines = [
        yaml.safe_dump(
            {k: tasks[k] for k in ("name", "description")}, sort_keys=False, width=100
        ).rstrip(),
        yaml.safe_dump({"env": tasks["env"]}, sort_keys=False).rstrip(),
        "tasks:",
    ]
    for task in tasks["tasks"]:
        flow = yaml.safe_dump(task, default_flow_style=True, sort_keys=False, width=10**6)
        lines.append(f"  - {flow.strip()}")
    write_atomic(tmp / "tasks.yaml", "\n".join(lines) + "\n")
    config = (
        f"# Flat PPO on the best design of task {result.task.name!r}, at its goals: one\n"
        "# network acting joint by joint, as examples/ppo_hebi.yaml.\n"
        "# Run: modrobot train train.yaml --out runs/<name>\n"
        "algorithm: ppo\n"
        "tasks: tasks.yaml\n"
        "env:\n"
        "  joint_features: true\n"
        "sharing: joint\n"
        f"num_envs: {2 * min(len(result.task.goals), 4)}\n"
        "envs_per_task: 2\n"
        "eval_every: 20\n"
        "eval_episodes: 10\n"
        "total_steps: 800000\n"
        "max_minutes: 10\n"
        "seed: 0\n"
    )
    write_atomic(tmp / "train.yaml", config)
    return ["tasks.yaml", "train.yaml"]


def obstacles_in_base(result: SearchResult) -> list[tuple[str, tuple[float, ...], np.ndarray]]:
    """The task's obstacles in the robot's base frame: (shape, size, pose 4x4)."""
    inv = np.linalg.inv(result.task.base)
    return [(o.shape, tuple(o.size), inv @ o.pose) for o in result.task.obstacles]


def _pictures(result: SearchResult, ev: Evaluation, asm: Assembly, tmp: Path) -> list[str]:
    """The design at each goal it reaches, the goal marked, the obstacles drawn (framed
    with the robot and the goal)."""
    import mujoco

    from ..assembly.outputs.scene import TARGET
    from ..kinematics.render import ExtraGeom, RobotRenderer, encode_png

    renderer = RobotRenderer(asm)
    renderer.extras = [
        ExtraGeom(shape, size, pose) for shape, size, pose in obstacles_in_base(result)
    ]
    files = []
    try:
        model, data = renderer.model, renderer.data
        geom = model.geom(TARGET).id
        model.geom_rgba[geom] = (0.1, 0.85, 0.25, 1.0)
        model.geom_size[geom, 0] = MARKER_SIZE
        model.geom_group[geom] = 0  # drawn with the floor
        body = model.body(TARGET).id
        mocap = int(model.body_mocapid[body])
        for i in range(len(result.task.goals)):
            q = ev.q[i] if i < len(ev.q) else None
            if q is None:
                continue
            goal = goal_in_base(result, i)
            data.mocap_pos[mocap] = goal
            mujoco.mj_forward(model, data)
            q = np.asarray(q, dtype=float)
            points = [goal] + [
                e.pose[:3, 3] + s * e.radius
                for e in renderer.extras
                for s in (np.ones(3), -np.ones(3))
            ]
            framing = renderer.framing([q], points)
            rgb = renderer.image(q, framing=framing)
            name = f"design_1_goal_{i}.png"
            write_atomic(tmp / name, encode_png(rgb))
            files.append(name)
    finally:
        renderer.close()
    return files


# ----------------------------------------------------------------------------- report
def report_json(result: SearchResult, builds: list[Assembly], files: list[str]) -> dict[str, Any]:
    """The report as plain data."""
    designs = []
    for k, (ev, asm) in enumerate(zip(result.best, builds, strict=True)):
        designs.append(
            {
                "rank": k + 1,
                "name": asm.name,
                "spec": f"design_{k + 1}.yaml",
                "feasible": bool(ev.feasible),
                "objective": float(ev.objective),
                "tightest": ev.tightest,
                "dof": int(asm.dof),
                "modules": [p.to_item() for p in ev.candidate.parts],
                "chain": ev.candidate.describe(),
                "margins": {k2: float(v) for k2, v in ev.margins.items()},
                "errors_m": [float(e) for e in ev.errors],
            }
        )
    task = result.task
    return {
        "task": task.name,
        "source": None if task.path is None else str(task.path),
        "method": result.method,
        "exact": result.exact,
        "seed": result.seed,
        "evaluations": result.evaluations,
        "space_size": result.space_size,
        "pruned": result.pruned,
        "elapsed_s": round(result.elapsed, 3),
        "feasible": result.feasible,
        "summary": result.summary(),
        "tightest": result.tightest,
        "tightest_margin": result.tightest_margin,
        "goals": [list(g.position) for g in task.goals],
        "designs": designs,
        "files": sorted(files),
    }


def _table(header: list[str], rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(3, len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]

    def line(cells: list[str]) -> str:
        out = [
            c.rjust(w) if i in right else c.ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths, strict=True))
        ]
        return "| " + " | ".join(out) + " |"

    rule = (
        "| "
        + " | ".join(("-" * (w - 1) + ":") if i in right else "-" * w for i, w in enumerate(widths))
        + " |"
    )
    return [line(header), rule, *(line(r) for r in rows)]


def _wrap(text: str, width: int = 80) -> list[str]:
    words, lines, cur = text.split(), [], ""
    for w in words:
        if cur and len(cur) + 1 + len(w) > width:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}" if cur else w
    return [*lines, cur] if cur else lines


def report_markdown(data: dict[str, Any]) -> str:
    """``report.md``: the search and the designs, in tables at most 80 columns wide."""
    how = "exhaustive enumeration (exact)" if data["exact"] else f"{data['method']} search"
    lines = [f"# Design search: {data['task']}", ""]
    lines += _wrap(
        f"{how}, seed {data['seed']}: {data['evaluations']:,} evaluations of "
        f"{_count(data['space_size'])} ({data['pruned']:,} chains pruned by reach), "
        f"{data['elapsed_s']:.1f} s."
    )
    lines += [""]
    lines += _wrap(data["summary"])
    lines += [""]
    if not data["designs"]:
        return "\n".join(lines) + "\n"
    rows = [
        [
            str(d["rank"]),
            "yes" if d["feasible"] else "no",
            f"{d['objective']:.4g}",
            str(d["dof"]),
            str(len(d["modules"])),
            d["tightest"],
            d["spec"],
        ]
        for d in data["designs"]
    ]
    lines += ["## Designs", ""]
    lines += _table(["#", "ok", "objective", "DoF", "mods", "tightest", "spec"], rows, {0, 2, 3, 4})
    for d in data["designs"]:
        lines += ["", f"## Design {d['rank']}: {d['name']}", ""]
        for k, m in enumerate(d["modules"]):
            params = ", ".join(f"{n}={show_value(v)}" for n, v in m.items() if n != "module")
            lines += _wrap(f"{k + 1}. {m['module']}" + (f" ({params})" if params else ""))
        lines += [""]
        margin_rows = [
            [name, f"{value:+.4f}", "ok" if value >= 0 else "VIOLATED"]
            for name, value in sorted(d["margins"].items(), key=lambda kv: kv[1])
        ]
        lines += _table(["constraint", "margin", "status"], margin_rows, {1})
        if d["rank"] == 1:
            pics = [f for f in data["files"] if f.startswith("design_1_goal_")]
            if pics:
                lines += [""]
                lines += [f"![goal {p.rsplit('_', 1)[1][:-4]}]({p})" for p in pics]
    return "\n".join(lines) + "\n"


def _count(size: int | None) -> str:
    return "a space too large to count" if size is None else f"a space of {size:,} candidates"
