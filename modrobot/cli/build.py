"""Build subcommands of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`):
``build``, ``validate``, ``info``, ``fk``, ``catalog``, ``cache`` and ``schema``.

Keep imports of heavy libraries inside the handlers: every command imports this file.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import UsageError
from . import command, load_assembly, new_console, new_table, parse_floats, short, vec


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser("build", help="build URDF, MJCF, scene and report from a spec")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("-o", "--out", metavar="DIR", help="output folder (default build/<name>)")
    p.add_argument("--validate", action="store_true", help="also check the URDF with yourdfpy")

    p = sub.add_parser("validate", help="check a spec end to end without writing anything")
    p.add_argument("spec")
    p.add_argument("--json", action="store_true", help="print the result as JSON")

    p = sub.add_parser("info", help="DoF, joints and limits, reach, home pose")
    p.add_argument("spec")
    p.add_argument("--json", action="store_true", help="print the report as JSON")

    p = sub.add_parser(
        "fk",
        help="end-effector pose at a joint configuration",
        description="Pose of a frame at a joint configuration; values outside the joint "
        "limits are computed with a warning on stderr.",
    )
    p.add_argument("spec")
    p.add_argument(
        "--q",
        nargs="+",
        required=True,
        metavar="Q",
        help="joint values (rad or m), space- or comma-separated",
    )
    p.add_argument("--frame", help="frame name (default: the end effector)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")

    p = sub.add_parser("catalog", help="list catalog modules, show one, or check modules")
    p.add_argument("action", nargs="?", choices=["list", "show", "check"], default="list")
    p.add_argument(
        "names",
        nargs="*",
        metavar="NAME",
        help="module name (show); modules to check (check; default: all)",
    )
    p.add_argument("--json", action="store_true", help="print as JSON")

    p = sub.add_parser(
        "cache",
        help="manage the xacro expansion cache (clear also cleans up after interrupted "
        "builds in build/)",
    )
    p.add_argument("action", choices=["clear", "info"])

    p = sub.add_parser("schema", help="print the JSON Schema of the spec format")
    p.add_argument("-o", "--out", metavar="FILE", help="write to FILE instead of stdout")


@command("build")
def _build(args: argparse.Namespace) -> int:
    asm = load_assembly(args)
    result = asm.build(args.out, validate=args.validate)
    rep = result.report
    print(
        f"built {rep['name']}: {rep['dof']} DoF, reach {rep['reach']:.4f} m, "
        f"end effector at home {vec(rep['home_ee_position'], 4)} m"
    )
    for name, path in result.files.items():
        print(f"  {path}")
        del name
    return 0


@command("validate")
def _validate(args: argparse.Namespace) -> int:
    from ..assembly.outputs.validate import validate_assembly

    asm = load_assembly(args)
    checks = validate_assembly(asm)
    if args.json:
        print(json.dumps({"name": asm.name, "ok": True, "checks": checks}, indent=2))
        return 0
    console = new_console()
    table = new_table("check", "result", title=f"{asm.name}: valid")
    for check in checks:
        table.add_row(check["check"], check["result"])
    console.print(table)
    return 0


@command("info")
def _info(args: argparse.Namespace) -> int:
    asm = load_assembly(args)
    rep = asm.report()
    if args.json:
        print(json.dumps(rep, indent=2))
        return 0
    console = new_console()
    console.print(
        f"[bold]{rep['name']}[/bold]: {rep['dof']} DoF, "
        f"{len(rep['modules'])} modules, mass {rep['mass']:.3f} kg"
    )
    console.print(f"base frame {rep['base_frame']}, end effector {rep['ee_frame']}")
    console.print(f"reach from the first joint axis: {rep['reach']:.4f} m")
    console.print(f"home pose q = {vec(rep['home'], 4)}")
    console.print(f"end effector at home: {vec(rep['home_ee_position'])} m")
    table = new_table(
        "joint",
        "type",
        "lower",
        "upper",
        "velocity",
        "effort",
        "kp",
        "kv",
        "damping",
        title="joints",
    )
    for j in rep["joints"]:
        table.add_row(
            j["name"],
            j["type"],
            "-" if j["lower"] is None else f"{j['lower']:.4g}",
            "-" if j["upper"] is None else f"{j['upper']:.4g}",
            f"{j['velocity']:g}",
            f"{j['effort']:g}",
            f"{j['kp']:g}",
            f"{j['kv']:g}",
            f"{j['damping']:g}",
        )
    console.print(table)
    table = new_table("id", "module", "mounted on", "parameters (not default)", title="modules")
    for inst in asm.instances:
        mount = "-" if inst.parent is None else f"{inst.parent}.{inst.connector}"
        defaults = inst.module.defaults()
        params = ", ".join(f"{k}={short(v)}" for k, v in inst.params if v != defaults[k]) or "-"
        table.add_row(inst.id, inst.module.name, mount, params)
    console.print(table)
    return 0


@command("fk")
def _fk(args: argparse.Namespace) -> int:
    import numpy as np

    asm = load_assembly(args)
    kin = asm.kinematics()
    q = parse_floats(args.q, "--q")
    frame = args.frame or asm.ee_frame
    pose = kin.fk(q, frame)
    for joint, value in zip(asm.joints, q, strict=True):
        lower, upper = joint.limits.lower, joint.limits.upper
        if lower is not None and upper is not None and not lower <= value <= upper:
            unit = "m" if joint.type == "prismatic" else "rad"
            print(
                f"warning: {joint.name} = {value:g} is outside its limits "
                f"[{lower:g}, {upper:g}] {unit} (the pose is computed all the same)",
                file=sys.stderr,
            )
    pos = pose[:3, 3]
    rot = pose[:3, :3]
    rpy = _rpy(rot)
    if args.json:
        print(
            json.dumps(
                {
                    "frame": frame,
                    "q": q,
                    "position": pos.tolist(),
                    "rotation": rot.tolist(),
                    "rpy": rpy,
                    "pose": pose.tolist(),
                },
                indent=2,
            )
        )
        return 0
    print(f"{frame} at q = {vec(q, 4)}:")
    print(f"  position {vec(pos)} m")
    print(f"  rpy      {vec(rpy)} rad")
    with np.printoptions(precision=6, suppress=True):
        print("  pose\n" + "\n".join("    " + line for line in str(pose).splitlines()))
    return 0


def _rpy(rot: Any) -> list[float]:
    import math

    pitch = math.asin(max(-1.0, min(1.0, -float(rot[2, 0]))))
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return [roll, pitch, yaw]


@command("catalog")
def _catalog(args: argparse.Namespace) -> int:
    from ..modules.catalog import Catalog

    catalog = Catalog.default().with_paths(args.catalog)
    if args.action == "show":
        if len(args.names) != 1:
            raise UsageError("catalog show: give one module name")
        return _show_module(catalog.get(args.names[0]), args.json)
    if args.action == "check":
        return _check_modules(catalog, args.names or catalog.names(), args.json)
    if args.names:
        raise UsageError("catalog list takes no names; did you mean 'catalog show NAME'?")
    if args.json:
        print(json.dumps([_module_json(m) for m in catalog], indent=2))
        return 0
    console = new_console()
    table = new_table(
        "module", "kind", "DoF", "family", "description", title=f"{len(catalog)} modules"
    )
    for m in catalog:
        desc = m.description if len(m.description) < 70 else m.description[:67] + "..."
        table.add_row(m.name, m.kind, str(m.dof), m.family or "-", desc)
    console.print(table)
    return 0


def _check_modules(catalog: Any, names: Sequence[str], as_json: bool) -> int:
    from ..errors import ModrobotError
    from ..modules.lint import lint_module

    results: list[dict[str, Any]] = []
    for name in names:
        catalog.get(name)  # unknown names are usage errors
        try:
            checks = lint_module(name, catalog)
            results.append({"module": name, "ok": True, "checks": checks})
        except ModrobotError as e:
            results.append({"module": name, "ok": False, "error": str(e)})
    if as_json:
        print(json.dumps(results, indent=2))
    else:
        console = new_console()
        table = new_table("module", "result", title="module checks")
        for r in results:
            detail = r["checks"][0]["result"] if r["ok"] else r["error"]
            warnings = [
                c["result"] for c in r.get("checks", []) if str(c["result"]).startswith("warning")
            ]
            table.add_row(
                r["module"], "; ".join([("ok: " if r["ok"] else "FAILED: ") + detail, *warnings])
            )
        console.print(table)
    failed = [r["module"] for r in results if not r["ok"]]
    if failed:
        raise ModrobotError(f"{len(failed)} module(s) failed their checks: {', '.join(failed)}")
    return 0


def _module_json(m: Any) -> dict[str, Any]:
    return {
        "name": m.name,
        "kind": m.kind,
        "family": m.family,
        "description": m.description,
        "path": str(m.path),
        "parameters": {p.name: p.to_json() for p in m.parameters},
        "connectors": {c.name: c.to_json() for c in m.connectors},
        "joints": {
            j.name: {
                "limits": {
                    "lower": j.limits.lower,
                    "upper": j.limits.upper,
                    "velocity": j.limits.velocity,
                    "effort": j.limits.effort,
                },
                "actuator": {
                    "kp": j.actuator.kp,
                    "kv": j.actuator.kv,
                    "damping": j.actuator.damping,
                    "armature": j.actuator.armature,
                    "frictionloss": j.actuator.frictionloss,
                },
            }
            for j in m.joints
        },
        "end_effectors": list(m.end_effectors),
    }


def _show_module(m: Any, as_json: bool) -> int:
    if as_json:
        print(json.dumps(_module_json(m), indent=2))
        return 0
    from rich.markup import escape

    console = new_console()
    console.print(f"[bold]{m.name}[/bold] ({m.kind}{', ' + m.family if m.family else ''})")
    console.print(escape(m.description))
    console.print(escape(f"folder: {m.path}"))
    if m.parameters:
        # two columns (the name; what it is, then its description) so that the
        # descriptions get the width of the terminal
        table = new_table("parameter", "type, default, range; description", title="parameters")
        for p in m.parameters:
            unit = f" {p.unit}" if p.unit else ""
            facts = [p.type, f"default {short(p.to_json()['default'])}{unit}"]
            if p.choices:
                facts.append("one of " + ", ".join(p.choices))
            elif p.range is not None:
                facts.append(f"in [{p.range[0]:g}, {p.range[1]:g}]{unit}")
            table.add_row(p.name, ", ".join(facts) + "\n[dim]" + escape(p.description) + "[/dim]")
            table.add_section()
        console.print(table)
    table = new_table("connector", "role", "link", "type", "size", "gender", title="connectors")
    for c in m.connectors:
        ctype = f"{c.type} (fits {', '.join(c.fits)})" if c.fits else c.type
        table.add_row(c.name, c.role, c.link, ctype, f"{c.size:g}", c.gender)
    console.print(table)
    if m.joints:
        table = new_table(
            "joint",
            "lower",
            "upper",
            "velocity",
            "effort",
            "kp",
            "kv",
            "damping",
            "armature",
            title="joints",
        )
        for j in m.joints:
            lim, act = j.limits, j.actuator
            table.add_row(
                j.name,
                "-" if lim.lower is None else f"{lim.lower:g}",
                "-" if lim.upper is None else f"{lim.upper:g}",
                f"{lim.velocity:g}",
                f"{lim.effort:g}",
                f"{act.kp:g}",
                f"{act.kv:g}",
                f"{act.damping:g}",
                f"{act.armature:g}",
            )
        console.print(table)
    if m.end_effectors:
        console.print("end effectors: " + ", ".join(m.end_effectors))
    return 0


@command("cache")
def _cache(args: argparse.Namespace) -> int:
    from ..assembly.xacro.expansion import cache_dir, cache_enabled, clear_cache_counts

    if args.action == "clear":
        from ..assembly.outputs.build import recover_builds

        n, kept = clear_cache_counts()
        print(f"removed {n} cached expansion{'s' if n != 1 else ''} from {cache_dir()}")
        if kept:
            s = "s" if kept != 1 else ""
            print(f"left {kept} other file{s} in {cache_dir()} (not cache entries of modrobot)")
        restored, removed = recover_builds(Path("build"))  # the default build folders
        for folder in restored:
            print(f"restored {folder}, left by an interrupted build")
        if removed:
            s = "s" if len(removed) != 1 else ""
            print(f"removed {len(removed)} leftover{s} of interrupted builds from build/")
        return 0
    folder = cache_dir()
    entries = list(folder.rglob("*.urdf")) if folder.is_dir() else []
    size = sum(p.stat().st_size for p in entries)
    state = "on" if cache_enabled() else "off (MODROBOT_NO_CACHE)"
    print(f"cache {state}: {folder}, {len(entries)} entries, {size / 1024:.1f} KiB")
    return 0


@command("schema")
def _schema(args: argparse.Namespace) -> int:
    from ..modules.catalog import Catalog
    from ..schema import spec_schema

    text = json.dumps(spec_schema(Catalog.default().with_paths(args.catalog)), indent=2) + "\n"
    if args.out:
        from .._files import write_atomic

        write_atomic(Path(args.out), text)
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0
