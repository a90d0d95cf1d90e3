"""Inverse kinematics, workspace, import and rendering, measured in one run.

Inverse kinematics, on targets made reachable by construction (the FK of a uniformly random
q within the limits), for every robot spec in examples/, for random arms (generic modules
and SCARAs, 1-12 DoF, as in the cross-backend test) and random trees (a torso with two
arms and a gripper):

- success rate (success reported *and* residual <= 1e-6 m), residuals, solve times;
- the same targets for a textbook damped-least-squares loop written on raw Pinocchio
  (fixed damping, full steps, from the home configuration, no limits, no restarts; what
  Pinocchio's documentation shows), for the ratio of times and success rates;
- unreachable targets (off the SCARA's plane, or far outside the arm's reach): every one
  must come back with ``success=False`` and the closest point, never an exception.

Then the workspace sampler against a raw Pinocchio loop over the same samples, the build
report's workspace summary, imports of example-robot-data's UR5 and Panda (time, FK error),
and an offscreen render through EGL.

Run: ``python benchmarks/bench_ik.py [--markdown docs/benchmarks.md] [--quick]``
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import best_of, machine, write_section

from modrobot import Assembly

ROOT = Path(__file__).resolve().parent.parent
TOL = 1e-6
"""A target counts as reached when the residual is at most this [m] (and success is True)."""


def examples() -> list[Path]:
    return sorted(p for p in (ROOT / "examples").glob("*.yaml") if "\nmodules:" in p.read_text())


def random_arm(rng: np.random.Generator) -> list:
    """A random arm of generic modules (1-12 joints, a sixth prismatic) or a SCARA."""
    dof = int(rng.integers(1, 13))
    if rng.random() < 0.5:
        yaws = rng.uniform(-3.14, 3.14, dof)
        return ["scara_base", *({"module": "scara_joint", "yaw": float(y)} for y in yaws),
                "scara_ee"]  # fmt: skip
    modules: list = [{"module": "fixed_base", "height": float(rng.uniform(0.02, 0.5))}]
    for _ in range(dof):
        if rng.random() < 0.2:
            modules.append(
                {"module": "elbow", "angle": float(rng.uniform(-3.1, 3.1)),
                 "length": float(rng.uniform(0.0, 0.1))}
            )  # fmt: skip
        if rng.random() < 0.25:
            modules.append({"module": "link", "length": float(rng.uniform(0.02, 0.4))})
        axis = rng.uniform(-1, 1, 3)
        axis = axis if np.abs(axis).max() > 0.1 else np.array([0.0, 0.0, 1.0])
        if rng.random() < 1 / 6:
            upper = float(rng.uniform(0.05, 0.25))
            modules.append(
                {"module": "prismatic", "axis": axis.tolist(),
                 "limits": {"lower": 0.0, "upper": upper}}
            )  # fmt: skip
        else:
            modules.append(
                {
                    "module": "revolute",
                    "axis": axis.tolist(),
                    "offset": [*rng.uniform(-0.08, 0.08, 2).tolist(), float(rng.uniform(0, 0.1))],
                    "out_offset": [
                        *rng.uniform(-0.08, 0.08, 2).tolist(),
                        float(rng.uniform(0, 0.1)),
                    ],
                }
            )
    modules.append({"module": "tool_flange", "length": float(rng.uniform(0.0, 0.2))})
    return modules


def random_tree(rng: np.random.Generator) -> list:
    """A torso on a waist joint with two random arms, the right one with a gripper."""
    modules: list = [
        {"module": "fixed_base", "height": float(rng.uniform(0.1, 0.8))},
        {"module": "revolute", "id": "waist"},
        {"module": "torso", "id": "torso", "shoulder_angle": float(rng.uniform(0.3, 2.8))},
    ]
    for side in ("left", "right"):
        for k in range(int(rng.integers(2, 5))):
            axis = rng.uniform(-1, 1, 3)
            axis = axis if np.abs(axis).max() > 0.1 else np.array([1.0, 0.0, 0.0])
            item = {"module": "revolute", "id": f"{side}{k}", "axis": axis.tolist()}
            if k == 0:
                item["attach"] = f"torso.{side}"
            modules.append(item)
            if rng.random() < 0.5:
                modules.append({"module": "link", "id": f"{side}_l{k}", "length": 0.15})
        modules.append({"module": "tool_flange", "id": f"{side}_hand"})
    modules.append({"module": "gripper", "id": "grip"})
    return modules


def textbook_ik(kin, fid: int, target: np.ndarray) -> tuple[bool, bool]:
    """Damped least squares on raw Pinocchio, as in its documentation: fixed damping, full
    steps from the home configuration, no joint limits, no restarts. Returns whether it got
    within TOL, and whether its q (angles brought into [-pi, pi)) is within the limits."""
    model, data = kin.model, kin.model.createData()
    q = kin.to_pinocchio(kin.neutral())
    for _ in range(1000):
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        err = target - data.oMf[fid].translation
        if err @ err <= TOL * TOL:
            x = q[: kin.dof].copy()
            turns = np.array([j.type != "prismatic" for j in kin._urdf.joints])
            x[turns] = np.mod(x[turns] + np.pi, 2 * np.pi) - np.pi  # angles mod 2 pi
            inside = kin._identity and bool(np.all((x >= kin.lower) & (x <= kin.upper)))
            return True, inside
        v = jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(3), err)
        q = pin.integrate(model, q, v)
    return False, False


def measure(kin, targets: list, frame: str | None = None, baseline: bool = True) -> dict:
    """Success rate, residuals and times of kin.ik (and of the textbook loop) on targets."""
    kin.ik(targets[0], frame=frame)  # seed cache
    times, residuals, ok = [], [], 0
    for target in targets:
        start = time.perf_counter()
        result = kin.ik(target, frame=frame)
        times.append(time.perf_counter() - start)
        residuals.append(result.residual)
        ok += result.success and result.residual <= TOL
    out = {
        "n": len(targets),
        "success": ok / len(targets),
        "max_residual": max(residuals),
        "median_residual": statistics.median(residuals),
        "median_ms": statistics.median(times) * 1e3,
        "p95_ms": float(np.percentile(times, 95)) * 1e3,
    }
    if baseline:
        fid = kin.frame_id(frame or kin.ee_frames[0])
        raw_times, raw_ok, raw_inside = [], 0, 0
        for target in targets[: min(len(targets), 400)]:
            start = time.perf_counter()
            success, inside = textbook_ik(kin, fid, target)
            raw_times.append(time.perf_counter() - start)
            raw_ok += success
            raw_inside += inside
        out["raw_success"] = raw_ok / len(raw_times)
        out["raw_inside"] = raw_inside / len(raw_times)
        out["raw_median_ms"] = statistics.median(raw_times) * 1e3
    return out


def unreachable(kin, targets: list) -> dict:
    """Every target must return success False and a finite closest point, no exception."""
    times, bad = [], 0
    for target in targets:
        start = time.perf_counter()
        result = kin.ik(target)
        times.append(time.perf_counter() - start)
        bad += result.success or not np.all(np.isfinite(result.position))
    return {"n": len(targets), "wrong": bad, "median_ms": statistics.median(times) * 1e3,
            "p95_ms": float(np.percentile(times, 95)) * 1e3}  # fmt: skip


def ik_rows(n: int, arms: int, per_arm: int) -> tuple[list, list, dict]:
    rows, bad_rows = [], []
    rng = np.random.default_rng(2024)
    for path in examples():
        asm = Assembly.from_yaml(path)
        kin = asm.kinematics()
        targets = [kin.position(kin.random_configuration(rng)) for _ in range(n)]
        rows.append((asm.name, asm.dof, "position", measure(kin, targets)))
        if asm.dof >= 6:
            poses = [kin.fk(kin.random_configuration(rng)) for _ in range(n // 4)]
            rows.append((asm.name, asm.dof, "pose", measure(kin, poses, baseline=False)))
        if "scara" in asm.name:  # below its plane
            far = [t - [0.0, 0.0, 0.2] for t in targets[: n // 10]]
        else:  # beyond its reach
            far = [t / np.linalg.norm(t) * 3.0 for t in targets[: n // 10]]
        bad_rows.append((asm.name, unreachable(kin, far)))
        print(f"{asm.name}: {rows[-1][3]}", flush=True)
    pooled: dict = {"arms": 0, "targets": 0, "ok": 0, "times": [], "max_residual": 0.0}
    trees: dict = {"arms": 0, "targets": 0, "ok": 0, "times": [], "max_residual": 0.0}
    for k in range(arms):
        for bucket, modules in ((pooled, random_arm(rng)), (trees, random_tree(rng))):
            if bucket is trees and k % 4:
                continue
            asm = Assembly.from_modules(modules, name=f"random{k}")
            kin = asm.kinematics()
            bucket["arms"] += 1
            bucket.setdefault("dofs", []).append(asm.dof)
            frames = asm.ee_frames if bucket is trees else (asm.ee_frame,)
            for frame in frames:
                for _ in range(per_arm // len(frames) + 1):
                    target = kin.position(kin.random_configuration(rng), frame)
                    start = time.perf_counter()
                    result = kin.ik(target, frame=frame)
                    bucket["times"].append(time.perf_counter() - start)
                    bucket["targets"] += 1
                    bucket["ok"] += result.success and result.residual <= TOL
                    bucket["max_residual"] = max(bucket["max_residual"], result.residual)
    print(
        f"random arms: {pooled['ok']}/{pooled['targets']}; trees {trees['ok']}/{trees['targets']}"
    )
    return rows, bad_rows, {"arms": pooled, "trees": trees}


def workspace_rows() -> list:
    from modrobot.assembly.outputs.report import make_report
    from modrobot.kinematics.workspace import sample_workspace, workspace_summary

    rows = []
    for path in examples():
        asm = Assembly.from_yaml(path)
        kin = asm.kinematics()
        fid = kin.frame_id(asm.ee_frame)
        model, data = kin.model, kin.model.createData()
        qs = np.random.default_rng(0).uniform(
            np.where(np.isfinite(kin.lower), kin.lower, -np.pi),
            np.where(np.isfinite(kin.upper), kin.upper, np.pi),
            size=(20000, kin.dof),
        )

        def raw(kin=kin, model=model, data=data, fid=fid, qs=qs) -> None:
            for q in qs:
                pin.computeFrameJacobian(
                    model, data, kin.to_pinocchio(q), fid, pin.LOCAL_WORLD_ALIGNED
                )

        sampled = best_of(lambda kin=kin: sample_workspace(kin, samples=20000), repeat=3)
        raw_time = best_of(raw, repeat=3)
        summary = best_of(lambda kin=kin: workspace_summary(kin), repeat=7)
        report = best_of(lambda asm=asm: make_report(asm), repeat=5)
        ws = sample_workspace(kin, samples=20000)
        rows.append((asm.name, sampled, raw_time, summary, report, ws))
        print(
            f"{asm.name}: workspace {sampled * 1e3:.0f} ms (raw loop {raw_time * 1e3:.0f} ms), "
            f"summary {summary * 1e3:.1f} ms, report {report * 1e3:.1f} ms",
            flush=True,
        )
    return rows


def import_rows() -> list:
    from modrobot.importers import import_urdf

    dist = importlib.metadata.distribution("example-robot-data")

    def find(suffix: str) -> Path:
        return next(
            Path(str(dist.locate_file(f))) for f in dist.files or () if str(f).endswith(suffix)
        )

    rows = []
    cases = [
        ("UR5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("Panda arm", "panda_description/urdf/panda.urdf", "panda_hand_tcp"),
        ("Panda + finger (prismatic)", "panda_description/urdf/panda.urdf", "panda_leftfinger"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for label, suffix, tip in cases:
            start = time.perf_counter()
            result = import_urdf(find(suffix), Path(tmp) / label.split()[0], tip=tip)
            elapsed = time.perf_counter() - start
            rep = result.report
            rows.append((label, rep, elapsed))
            print(f"import {label}: {elapsed:.2f} s, FK error {rep['fk_error']:.1e} m", flush=True)
    return rows


def render_row() -> tuple[float, float, float] | None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from modrobot.errors import RenderError
    from modrobot.kinematics.render import RobotRenderer

    asm = Assembly.from_yaml(ROOT / "examples" / "arm_6dof.yaml")
    try:
        start = time.perf_counter()
        renderer = RobotRenderer(asm, 800, 600)
        first = time.perf_counter() - start
        again = best_of(renderer.image, repeat=5)
        robot = np.isin(renderer.geom_ids(), renderer.robot_geoms).mean()
        renderer.close()
    except RenderError as e:
        print(f"render: {e}")
        return None
    print(f"render: first {first:.2f} s (GL context, scene), then {again * 1e3:.1f} ms; "
          f"robot on {robot:.1%} of the pixels")  # fmt: skip
    return first, again, float(robot)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", type=Path, help="write the results into this file")
    parser.add_argument("--quick", action="store_true", help="fewer targets (a smoke run)")
    args = parser.parse_args()
    n, arms, per_arm = (200, 8, 20) if args.quick else (2000, 60, 50)

    rows, bad_rows, pooled = ik_rows(n, arms, per_arm)
    ws_rows = workspace_rows()
    imports = import_rows()
    render = render_row()

    lines = [
        "## Inverse kinematics, workspace, import, rendering",
        "",
        f"Measured with `python benchmarks/bench_ik.py --markdown docs/benchmarks.md` on "
        f"{machine()}, {time.strftime('%Y-%m-%d')}. Targets are the FK of uniformly random "
        f"configurations within the limits (reachable by construction); a target counts as "
        f"reached when `success` is true and the residual is at most {TOL:g} m (the solver's "
        "own tolerance is 1e-9 m). *Textbook* is damped least squares written on raw Pinocchio "
        "as in its documentation (fixed damping, full steps from home, no limits, no "
        "restarts), on the same targets (400 of them); *in limits* counts its solutions within "
        "the joint limits once angles are brought into [-pi, pi).",
        "",
        "| robot | DoF | target | n | reached | max residual | median residual | median | p95 | "
        "textbook reached | textbook median |",
        "| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, dof, kind, r in rows:
        raw = (
            f"{r['raw_success']:.1%} ({r['raw_inside']:.1%} in limits) | "
            f"{r['raw_median_ms']:.3f} ms"
            if "raw_success" in r
            else "- | -"
        )
        lines.append(
            f"| {name} | {dof} | {kind} | {r['n']} | {r['success']:.2%} | "
            f"{r['max_residual']:.1e} m | {r['median_residual']:.1e} m | "
            f"{r['median_ms']:.3f} ms | {r['p95_ms']:.2f} ms | {raw} |"
        )
    for label, b in (("random arms", pooled["arms"]), ("random trees", pooled["trees"])):
        t = np.array(b["times"]) * 1e3
        lines.append(
            f"| {label}: {b['arms']} robots | {min(b['dofs'])}-{max(b['dofs'])} | position | "
            f"{b['targets']} | "
            f"{b['ok'] / b['targets']:.2%} | {b['max_residual']:.1e} m | - | "
            f"{np.median(t):.3f} ms | {np.percentile(t, 95):.2f} ms | - | - |"
        )
    lines += [
        "",
        "Unreachable targets (the SCARAs: 0.2 m below their plane; the arms: 3 m from the base): "
        "every one must return `success=False` with the closest point found.",
        "",
        "| robot | n | wrongly reported reached or raised | median | p95 |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for name, u in bad_rows:
        lines.append(
            f"| {name} | {u['n']} | {u['wrong']} | {u['median_ms']:.2f} ms | {u['p95_ms']:.2f} ms |"
        )
    lines += [
        "",
        "Workspace: `sample_workspace` with 20000 samples against a raw Pinocchio loop computing "
        "the same frame Jacobians; the build report's summary (1000 samples) and the whole "
        "report (reach, workspace, home pose) as `modrobot build` makes it.",
        "",
        "| robot | sample_workspace | raw loop | ratio | report summary | whole report | "
        "dimension | reach | volume / area |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for name, sampled, raw_time, summary, report, ws in ws_rows:
        size = f"{ws.volume:.3f} m³" if ws.dimension == 3 else f"{ws.area:.3f} m²"
        lines.append(
            f"| {name} | {sampled * 1e3:.0f} ms | {raw_time * 1e3:.0f} ms | "
            f"{sampled / raw_time:.2f} | {summary * 1e3:.1f} ms | {report * 1e3:.1f} ms | "
            f"{ws.dimension} | {ws.reach:.4f} m | {size} |"
        )
    lines += [
        "",
        "Imports of example-robot-data's arms (`import_urdf`, meshes converted to STL): FK of "
        "every imported link against Pinocchio on the original URDF, 51 configurations.",
        "",
        "| robot | chain | joints | links | meshes | time | FK error (position) | "
        "FK error (rotation) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for label, rep, elapsed in imports:
        lines.append(
            f"| {label} | {rep['base']} -> {rep['tip']} | {rep['dof']} | {len(rep['links'])} | "
            f"{rep['meshes']} | {elapsed:.2f} s | {rep['fk_error']:.1e} m | "
            f"{rep['fk_rotation_error']:.1e} |"
        )
    if render is not None:
        first, again, robot = render
        lines += [
            "",
            f"Rendering `examples/arm_6dof.yaml` at 800x600 through EGL (Mesa, CPU): "
            f"{first:.2f} s for the first picture (OpenGL context, scene compilation), "
            f"{again * 1e3:.1f} ms for each next one; the robot covers {robot:.1%} of the "
            "pixels (MuJoCo's segmentation).",
        ]
    if args.markdown:
        write_section(args.markdown, "bench-ik", "\n".join(lines))
        print(f"wrote {args.markdown}")
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
