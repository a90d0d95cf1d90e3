"""The build report: what a person or a program needs to know about a built robot."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..._version import __version__
from ...kinematics.workspace import estimate_reach, workspace_summary
from ...modules.parameters import show_value

if TYPE_CHECKING:
    from ..assembly import Assembly


def make_report(asm: Assembly) -> dict[str, Any]:
    """The content of ``report.json`` for ``asm``."""
    kin = asm.kinematics()
    home = asm.home
    joints = []
    for j in asm.joints:
        joints.append(
            {
                "name": j.name,
                "type": j.type,
                "lower": j.limits.lower,
                "upper": j.limits.upper,
                "velocity": j.limits.velocity,
                "effort": j.limits.effort,
                "kp": j.actuator.kp,
                "kv": j.actuator.kv,
                "damping": j.actuator.damping,
                "armature": j.actuator.armature,
                "instance": j.instance,
            }
        )
    modules = [
        {
            "id": inst.id,
            "module": inst.module.name,
            "kind": inst.module.kind,
            "params": {k: list(v) if isinstance(v, tuple) else v for k, v in inst.params},
            "parent": inst.parent,
            "connector": inst.connector,
        }
        for inst in asm.instances
    ]
    return {
        "name": asm.name,
        "modrobot_version": __version__,
        "dof": asm.dof,
        "joints": joints,
        "base_frame": asm.base_frame,
        "ee_frame": asm.ee_frame,
        "ee_site": asm.ee_frame,
        "ee_frames": list(asm.ee_frames),
        "modules": modules,
        "home": home.tolist(),
        "home_ee_position": [round(float(v), 12) for v in kin.position(home)],
        "reach": round(estimate_reach(kin), 9),
        "workspace": workspace_summary(kin),
        "mass": round(kin.mass(), 9),
        "assembly_key": asm.key,
    }


def report_markdown(report: dict[str, Any]) -> str:
    """``report.md``: the report as Markdown tables."""
    x, y, z = report["home_ee_position"]
    lines = [
        f"# {report['name']}",
        "",
        "| property | value |",
        "| --- | --- |",
        f"| degrees of freedom | {report['dof']} |",
        f"| base frame | `{report['base_frame']}` |",
        f"| end-effector frame | `{report['ee_frame']}` (MJCF site `{report['ee_site']}`) |",
        f"| end effector at home | ({x:.6f}, {y:.6f}, {z:.6f}) m |",
        f"| reach from the first axis | {report['reach']:.4f} m |",
        *_workspace_rows(report.get("workspace")),
        f"| mass | {report['mass']:.4f} kg |",
        f"| modrobot | {report['modrobot_version']} |",
        "",
        "## Joints",
        "",
        "| joint | type | lower | upper | velocity | effort | kp | kv | damping |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for j in report["joints"]:
        lo = "-" if j["lower"] is None else f"{j['lower']:.4g}"
        hi = "-" if j["upper"] is None else f"{j['upper']:.4g}"
        lines.append(
            f"| `{j['name']}` | {j['type']} | {lo} | {hi} | {j['velocity']:g} | "
            f"{j['effort']:g} | {j['kp']:g} | {j['kv']:g} | {j['damping']:g} |"
        )
    lines += [
        "",
        "## Modules",
        "",
        "| id | module | mounted on | parameters |",
        "| --- | --- | --- | --- |",
    ]
    for m in report["modules"]:
        mount = "-" if m["parent"] is None else f"`{m['parent']}.{m['connector']}`"
        params = ", ".join(f"{k}={show_value(v)}" for k, v in m["params"].items()) or "-"
        lines.append(f"| `{m['id']}` | {m['module']} | {mount} | {params} |")
    return "\n".join(lines) + "\n"


def _workspace_rows(ws: dict[str, Any] | None) -> list[str]:
    """Rows of the property table that summarize the sampled workspace."""
    if not ws:
        return []
    lo, hi = ws["bbox_min"], ws["bbox_max"]
    box = ", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in zip(lo, hi, strict=True))
    size = {3: f"volume {ws['volume']:.4f} m³", 2: f"area {ws['area']:.4f} m²"}
    manip = ws["manipulability"]
    below = ws.get("below_floor", 0.0)
    floor = f", {100 * below:.1f} % below the floor (z < 0)" if below else ""
    return [
        f"| workspace ({ws['samples']} samples) | {ws['dimension']}-dimensional, "
        f"{size.get(ws['dimension'], 'no volume')}{floor} |",
        f"| workspace bounding box (x, y, z) | {box} m |",
        f"| manipulability (min / median / max) | {manip['min']:.3g} / {manip['median']:.3g} / "
        f"{manip['max']:.3g} {manip['unit']} |",
    ]
