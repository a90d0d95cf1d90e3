"""Kinematics subcommands of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`):
``ik``, ``workspace``, ``render`` and ``import-urdf``.

Keep imports of heavy libraries inside the handlers: ``modrobot build`` imports this file.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..errors import UsageError
from . import command, load_assembly, parse_floats, vec

EXIT_UNREACHABLE = 3
"""Exit status of ``modrobot ik`` when the target is not reached."""

MAX_SAMPLES = 1_000_000
"""Most configurations ``modrobot workspace`` samples (``workspace.MAX_SAMPLES``; not
imported here, to keep ``modrobot build`` light)."""


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser(
        "ik",
        help="joint values that put a frame at a target (inverse kinematics)",
        description="Joint values that put a frame at a target position (and orientation).",
        epilog=f"Exit status: 0 reached; {EXIT_UNREACHABLE} not reachable (the closest point "
        "and the residual are printed); 2 bad input.",
    )
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument(
        "--target", nargs="+", required=True, metavar="X", help="target position x y z [m]"
    )
    p.add_argument("--rpy", nargs="+", metavar="A", help="target orientation roll pitch yaw [rad]")
    p.add_argument("--frame", help="frame to move (default: the first end effector)")
    p.add_argument("--q0", nargs="+", metavar="Q", help="first guess (rad or m)")
    p.add_argument("--posture", nargs="+", metavar="Q", help="preferred configuration")
    p.add_argument("--tol", type=float, default=1e-9, help="position tolerance [m]")
    p.add_argument(
        "--json",
        action="store_true",
        help=f"print the result as JSON (the exit status is {EXIT_UNREACHABLE} all the same "
        "when the target is not reached)",
    )

    p = sub.add_parser(
        "workspace", help="sample the reachable workspace: numbers (JSON, Markdown) and a plot"
    )
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("--targets", metavar="FILE", help="YAML/JSON list of [x, y, z] to check")
    p.add_argument("-o", "--out", metavar="DIR", help="output folder (default build/<name>-ws)")
    p.add_argument("--frame", help="frame to follow (default: the first end effector)")
    p.add_argument(
        "--samples",
        type=int,
        default=20000,
        help=f"configurations sampled (at most {MAX_SAMPLES})",
    )
    p.add_argument(
        "--above-floor",
        action="store_true",
        help="leave out the samples that put the frame below the floor (z < 0)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")

    p = sub.add_parser(
        "render", help="a picture of the robot, or an MP4 video of a joint path (offscreen)"
    )
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("--q", nargs="+", metavar="Q", help="joint values (default: home)")
    p.add_argument(
        "--q-path",
        metavar="CSV",
        help="a video instead: joint values, one row per frame (header of joint names "
        "optional; a 't' column [s] times the rows, interpolated to --fps); needs the "
        "video extra",
    )
    p.add_argument(
        "--fps", type=float, default=25.0, help="video frame rate [frames/s] (default 25)"
    )
    p.add_argument(
        "-o", "--out", metavar="FILE", help="PNG file (default <name>.png), MP4 with --q-path"
    )
    p.add_argument("--width", type=int, default=800, help="image width [pixels]")
    p.add_argument("--height", type=int, default=600, help="image height [pixels]")
    p.add_argument("--azimuth", type=float, default=135.0, help="camera azimuth [deg]")
    p.add_argument("--elevation", type=float, default=-25.0, help="camera elevation [deg]")

    p = sub.add_parser(
        "import-urdf", help="turn a serial chain of a URDF into a spec over catalog modules"
    )
    p.add_argument("urdf", help="the robot's URDF file")
    p.add_argument("--base", metavar="LINK", help="first link of the chain (default: the root)")
    p.add_argument("--tip", metavar="LINK", help="last link (default: the only leaf)")
    p.add_argument("-o", "--out", metavar="DIR", help="output folder (default imported/<name>)")
    p.add_argument("--name", help="robot name (default: the URDF's)")
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="folder holding ROS packages, for package:// URIs (repeatable)",
    )
    p.add_argument("--json", action="store_true", help="print the import report as JSON")


def _rotation(values: list[float]) -> Any:
    import pinocchio as pin

    if len(values) != 3:
        raise UsageError(f"--rpy: expected 3 values (roll pitch yaw in rad), got {len(values)}")
    return pin.rpy.rpyToMatrix(*values)


def _finite(values: list[str], what: str) -> list[float]:
    import math

    out = parse_floats(values, what)
    bad = [v for v in out if not math.isfinite(v)]
    if bad:
        raise UsageError(f"{what}: expected finite numbers, got {bad[0]}")
    return out


@command("ik")
def _ik(args: argparse.Namespace) -> int:
    import math

    target = _finite(args.target, "--target")
    if len(target) != 3:
        raise UsageError(f"--target: expected 3 values (x y z in m), got {len(target)}")
    rotation = _rotation(_finite(args.rpy, "--rpy")) if args.rpy else None
    q0 = _finite(args.q0, "--q0") if args.q0 else None
    posture = _finite(args.posture, "--posture") if args.posture else None
    if not (args.tol > 0 and math.isfinite(args.tol)):
        raise UsageError(f"--tol: expected a positive distance in m, got {args.tol:g}")
    asm = load_assembly(args)
    kin = asm.kinematics()
    result = kin.ik(target, q0, rotation=rotation, frame=args.frame, posture=posture, tol=args.tol)
    status = 0 if result.success else EXIT_UNREACHABLE
    if args.json:
        print(json.dumps({"target": target, **result.to_json()}, indent=2))
        return status
    where = f"{result.frame} -> {vec(target)} m"
    if result.success:
        rot = (
            ""
            if result.orientation_error is None
            else f", orientation error {result.orientation_error:.1e} rad"
        )
        print(
            f"{where}: reached, residual {result.residual:.1e} m{rot} "
            f"({result.iterations} iterations, {result.attempts} attempt"
            f"{'s' if result.attempts > 1 else ''})"
        )
    else:
        rot = (
            ""
            if result.orientation_error is None
            else f", orientation error {result.orientation_error:.4f} rad"
        )
        print(
            f"{where}: not reachable; closest point {vec(result.position)} m, "
            f"{result.residual:.6f} m away{rot}"
        )
    print(f"  q = {vec(result.q)}")
    print(f"  joints: {', '.join(asm.joint_names)}")
    return status


def load_targets(path: str) -> Any:
    """Target positions from a YAML or JSON file: a list of ``[x, y, z]`` [m], or a mapping
    with such a list under ``targets``.

    Raises:
        SpecError: Unreadable file or a malformed list; the message gives file and line.
    """
    import math

    import numpy as np

    from .._checks import check_mapping, kind_of
    from .._yaml import line_of, load_yaml, read_source
    from ..errors import SpecError, Where

    data = load_yaml(read_source(path), path)
    top = Where(path, line_of(data, "targets") if isinstance(data, dict) else 1)
    if isinstance(data, dict):
        check_mapping(data, top, allowed=("targets",), required=("targets",))
        data = data["targets"]
    if not isinstance(data, list) or not data:
        raise SpecError(
            top, f"expected a non-empty list of [x, y, z] positions, got {kind_of(data)}"
        )
    out = []
    for i, item in enumerate(data):
        here = Where(path, line_of(data, i), f"targets[{i}]")
        ok = (
            isinstance(item, list)
            and len(item) == 3
            and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in item
            )
        )
        if not ok:
            found = f"a list of {len(item)} items" if isinstance(item, list) else kind_of(item)
            raise SpecError(here, f"expected 3 numbers (x, y, z in m), got {found}")
        out.append([float(v) for v in item])
    return np.array(out)


@command("workspace")
def _workspace(args: argparse.Namespace) -> int:
    from .._files import write_atomic
    from ..kinematics.plot import save_workspace_plot
    from ..kinematics.workspace import check_targets, sample_workspace

    if not 1 <= args.samples <= MAX_SAMPLES:
        raise UsageError(
            f"--samples: expected a number from 1 to at most {MAX_SAMPLES}, got {args.samples}"
        )
    asm = load_assembly(args)
    targets = load_targets(args.targets) if args.targets else None
    kin = asm.kinematics()
    ws = sample_workspace(
        kin, args.frame, samples=args.samples, seed=args.seed, above_floor=args.above_floor
    )
    checks = check_targets(kin, targets, args.frame) if targets is not None else []
    out = Path(args.out) if args.out else Path("build") / f"{asm.name}-ws"
    summary = {"name": asm.name, **ws.summary(), "targets": [c.to_json() for c in checks]}
    write_atomic(out / "workspace.json", json.dumps(summary, indent=2) + "\n")
    write_atomic(out / "workspace.md", workspace_markdown(summary))
    save_workspace_plot(out / "workspace.png", ws, checks, asm.name)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(_describe(summary))
    for c in checks:
        state = "reachable" if c.reachable else f"NOT reachable ({c.distance:.4f} m away)"
        print(f"  target {vec(c.target.tolist(), 4)} m: {state}")
    for name in ("workspace.json", "workspace.md", "workspace.png"):
        print(f"  {out / name}")
    return 0


def _describe(s: dict[str, Any]) -> str:
    size = {3: f"volume {s['volume']:.4f} m³", 2: f"area {s['area']:.4f} m²"}
    text = (
        f"{s['name']} ({s['frame']}): reach {s['reach']:.4f} m, {s['dimension']}-dimensional "
        f"workspace, {size.get(s['dimension'], 'no volume')}, {s['samples']} samples"
    )
    if s["above_floor"]:
        return text + f" ({_percent(s['below_floor'])} below the floor left out)"
    if s["below_floor"]:
        return text + f", {_percent(s['below_floor'])} of them below the floor (z < 0)"
    return text


def _percent(fraction: float) -> str:
    return f"{100 * fraction:.1f} %" if fraction >= 0.001 or fraction == 0 else "< 0.1 %"


def workspace_markdown(s: dict[str, Any]) -> str:
    """``workspace.md``: the workspace numbers and target checks as Markdown."""
    m = s["manipulability"]
    lines = [
        f"# Workspace of {s['name']}",
        "",
        f"Frame `{s['frame']}`, {s['samples']} configurations sampled uniformly within the "
        "joint limits.",
        "",
        "| property | value |",
        "| --- | --- |",
        f"| reach from the first joint axis | {s['reach']:.4f} m |",
        f"| dimension | {s['dimension']} |",
        f"| bounding box min (x, y, z) | {vec(s['bbox_min'], 4)} m |",
        f"| bounding box max (x, y, z) | {vec(s['bbox_max'], 4)} m |",
        *_measure_rows(s),
        f"| below the floor (z < 0) | {_percent(s['below_floor'])} of the samples"
        f"{', left out' if s['above_floor'] else ''} |",
        f"| manipulability min / p5 / median / mean / max | {m['min']:.4g} / {m['p5']:.4g} / "
        f"{m['median']:.4g} / {m['mean']:.4g} / {m['max']:.4g} {m['unit']} |",
    ]
    if s["targets"]:
        lines += [
            "",
            "## Targets",
            "",
            "| target [m] | reachable | distance [m] | closest point [m] |",
            "| --- | --- | ---: | --- |",
        ]
        for t in s["targets"]:
            lines.append(
                f"| {vec(t['target'], 4)} | {'yes' if t['reachable'] else 'no'} | "
                f"{t['distance']:.3g} | {vec(t['closest'], 4)} |"
            )
    return "\n".join(lines) + "\n"


def _measure_rows(s: dict[str, Any]) -> list[str]:
    """The volume row of a 3-D workspace, the area row of a planar one (none otherwise)."""
    if s["dimension"] == 3:
        rows = [f"| volume (estimate) | {s['volume']:.4f} m³ |"]
    elif s["dimension"] == 2:
        rows = [f"| area (estimate, in its plane) | {s['area']:.4f} m² |"]
    else:
        return []
    return [*rows, f"| grid cell | {s['cell']:.4f} m |"]


@command("render")
def _render(args: argparse.Namespace) -> int:
    if args.q_path is not None:
        return _render_video(args)
    if args.fps != 25.0:
        raise UsageError("--fps needs --q-path (a video)")
    from ..kinematics.render import render_png

    asm = load_assembly(args)
    q = parse_floats(args.q, "--q") if args.q else None
    out = Path(args.out) if args.out else Path(f"{asm.name}.png")
    if out.suffix.lower() != ".png":
        raise UsageError(f"-o: expected a .png file, got {str(out)!r}")
    render_png(
        asm,
        out,
        q,
        width=args.width,
        height=args.height,
        azimuth=args.azimuth,
        elevation=args.elevation,
    )
    print(f"rendered {asm.name} ({args.width}x{args.height}): {out}")
    return 0


def _render_video(args: argparse.Namespace) -> int:
    """``render --q-path``: the MP4 video of a joint path."""
    import math

    from ..kinematics.video import MAX_FPS, need_video

    if args.q:
        raise UsageError("--q and --q-path: choose one (a picture, or a video of a path)")
    if not (math.isfinite(args.fps) and 0 < args.fps <= MAX_FPS):
        raise UsageError(
            f"--fps: expected a frame rate above 0, at most {MAX_FPS:g}, got {args.fps:g}"
        )
    if args.width % 2 or args.height % 2:
        raise UsageError(
            f"--width, --height: a video needs an even width and height, got "
            f"{args.width}x{args.height}"
        )
    need_video("modrobot render --q-path")
    from ..kinematics.video import read_joint_path, render_video

    asm = load_assembly(args)
    out = Path(args.out) if args.out else Path(f"{asm.name}.mp4")
    if out.suffix.lower() != ".mp4":
        raise UsageError(f"-o: expected an .mp4 file with --q-path, got {str(out)!r}")
    frames = read_joint_path(args.q_path, asm.joint_names).frames(args.fps)
    count = render_video(
        asm,
        out,
        frames,
        fps=args.fps,
        width=args.width,
        height=args.height,
        azimuth=args.azimuth,
        elevation=args.elevation,
    )
    print(
        f"rendered {asm.name} ({args.width}x{args.height}, {count} frames at {args.fps:g} "
        f"frames/s, {count / args.fps:.2f} s): {out}"
    )
    return 0


@command("import-urdf")
def _import_urdf(args: argparse.Namespace) -> int:
    from ..importers import import_urdf

    result = import_urdf(
        args.urdf,
        args.out,
        base=args.base,
        tip=args.tip,
        name=args.name,
        package_dirs=args.package_dir,
    )
    if args.json:
        print(json.dumps(result.report, indent=2))
        return 0
    rep = result.report
    print(
        f"imported {rep['name']}: {rep['base']} -> {rep['tip']}, {rep['dof']} joints, "
        f"{len(rep['links'])} links, {rep['meshes']} meshes; FK of every link reproduced to "
        f"{rep['fk_error']:.1e} m"
    )
    for warning in rep["warnings"]:
        print(f"  note: {warning}")
    print(f"  spec: {result.spec_path}")
    print(f"  modules: {result.modules_dir}")
    return 0
