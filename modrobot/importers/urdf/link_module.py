"""Writing the module folder of one imported link: ``module.yaml``, the xacro macro, and
the link's meshes converted beside them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from lxml import etree as ET

from ..._checks import is_identifier
from ...modules.parameters import format_float
from ..meshes import MESH_SUFFIX, convert_mesh, resolve_uri
from .chain import Part
from .model import Geometry, Inertial, Origin, UrdfJoint, UrdfRobot

MIN_MASS = 1e-6
"""Mass given to a moving body that has none (MuJoCo needs one) [kg]."""

MIN_RADIUS = 0.01
"""Radius of the smallest body a repaired inertia describes [m]: a link whose inertia is
not physical gets principal moments of at least those of a solid sphere of its mass and
this radius, ``2/5 m r^2``."""

MIN_INERTIA = 1e-12
"""Smallest principal moment written [kg m^2]; MuJoCo refuses a tensor whose eigenvalues
are not clearly above its ``mjMINVAL`` (1e-15): ~1e-14 is the edge."""

TRIANGLE_MARGIN = 1e-6
"""Relative margin by which a repaired tensor satisfies the triangle inequality
(``A + B >= C``, which MuJoCo checks exactly after its own eigen-decomposition)."""

XACRO_NS = "http://www.ros.org/wiki/xacro"


def write_link_module(
    robot: UrdfRobot,
    part: Part,
    folder: Path,
    package_dirs: Sequence[str | Path],
    notes: list[str],
    needs_mass: bool,
) -> int:
    """Write the module folder of ``part``; returns the number of meshes written."""
    folder.mkdir(parents=True)
    root = ET.Element("robot", nsmap={"xacro": XACRO_NS})
    macro = ET.SubElement(root, f"{{{XACRO_NS}}}macro", {"name": part.module, "params": ""})
    meshes: dict[Path, tuple[str, Any]] = {}
    mass = 0.0
    inertials = physical_inertials(robot, part, notes)
    for link, local in part.local.items():
        source = robot.links[link]
        el = ET.SubElement(macro, "link", {"name": local})
        inertial = inertials[link]
        if inertial is not None:
            mass += inertial.mass
            _inertial_el(el, inertial)
        counts = {"visual": 0, "collision": 0}
        for geo in source.geometry:
            geo_el = ET.SubElement(el, geo.tag)
            _origin_el(geo_el, geo.origin)
            shape = ET.SubElement(ET.SubElement(geo_el, "geometry"), geo.shape)
            rgba = geo.rgba
            if geo.shape == "mesh":
                src = resolve_uri(geo.filename or "", robot.path, package_dirs, geo.line)
                if src not in meshes:
                    rel = f"meshes/{geo.tag}{counts[geo.tag]}{MESH_SUFFIX}"
                    color = convert_mesh(src, folder / rel, robot.path, geo.line, notes)
                    meshes[src] = (rel, color)
                rel, color = meshes[src]
                shape.set("filename", rel)
                if any(s != 1.0 for s in geo.size):
                    shape.set("scale", _vec(geo.size))
                rgba = rgba or color
            else:
                _shape(shape, geo)
            if geo.tag == "visual" and rgba is not None:
                mat = ET.SubElement(geo_el, "material", {"name": f"{local}_{counts[geo.tag]}"})
                ET.SubElement(mat, "color", {"rgba": _vec(rgba)})
            counts[geo.tag] += 1
    if needs_mass and mass <= 0.0:
        first = next(iter(part.local.values()))
        el = macro.find(f"link[@name='{first}']")
        moment = _minimum_moment(MIN_MASS)
        _inertial_el(el, Inertial(Origin(), MIN_MASS, (moment, 0.0, 0.0, moment, 0.0, moment)))
        notes.append(
            f"link {part.link!r} moves but has no mass: given {MIN_MASS:g} kg and "
            f"{moment:g} kg m^2 (a {MIN_RADIUS * 100:g} cm sphere) so that MuJoCo accepts it "
            "(FK is unaffected)"
        )
    for joint in part.extras:
        parent = part.local[joint.parent]
        _fixed(macro, f"{part.local[joint.child]}_mount", parent, part.local[joint.child], joint)
    if part.next is not None:
        ET.SubElement(macro, "link", {"name": "out"})
        _fixed(macro, "out_mount", "link", "out", part.next)
    xacro_text = ET.tostring(root, encoding="unicode", pretty_print=True)
    (folder / f"{part.module}.urdf.xacro").write_text(
        '<?xml version="1.0"?>\n' + xacro_text, encoding="utf-8"
    )
    (folder / "module.yaml").write_text(_metadata(robot, part), encoding="utf-8")
    return len(meshes)


def _metadata(robot: UrdfRobot, part: Part) -> str:
    connectors: dict[str, Any] = {}
    if part.kind != "base":
        connectors["in"] = {
            "role": "input",
            "link": "link",
            "type": "iso_flange",
            "size": 63,
            "gender": "female",
            "description": f"the frame of {part.link!r}",
        }
    if part.next is not None:
        connectors["out"] = {
            "role": "output",
            "link": "out",
            "type": "iso_flange",
            "size": 63,
            "gender": "male",
            "description": f"origin of joint {part.next.name!r}",
        }
    else:
        connectors["out"] = {
            "role": "output",
            "link": "link",
            "type": "iso_flange",
            "size": 63,
            "gender": "male",
            "description": f"the frame of {part.link!r}, for more modules",
        }
        connectors["tool"] = {
            "role": "output",
            "link": "link",
            "type": "tool_mount",
            "size": 40,
            "gender": "male",
            "description": f"the frame of {part.link!r}, for a tool",
        }
    meta: dict[str, Any] = {
        "name": part.module,
        "kind": part.kind,
        "family": robot.name if is_identifier(robot.name) else None,
        "id_prefix": part.id,
        "description": f"Link {part.link!r} of {robot.path.name}, imported by modrobot "
        "import-urdf: its inertia and geometry"
        + (f", and the origin of joint {part.next.name!r} at `out`." if part.next else "."),
        "connectors": connectors,
    }
    if meta["family"] is None:
        del meta["family"]
    if part.kind == "tool":
        leaves = [v for k, v in part.local.items() if k != part.link]
        meta["end_effectors"] = ["link", *leaves]
    return yaml.safe_dump(meta, sort_keys=False, width=100)


def physical_inertials(robot: UrdfRobot, part: Part, notes: list[str]) -> dict[str, Any]:
    """The inertial to write for each original link of ``part`` (``None``: none).

    A massless link gets none. A link fixed to another link of the module (a side branch)
    whose inertia is not physical (a point mass, a negative or zero principal moment, or
    moments that break the triangle inequality) is merged into that link: the two become
    one rigid body with their total mass, centre of mass and inertia (exact, as the
    original's rigidly joined links are one body). What is still not physical at the
    module's own link is repaired (:func:`_repair`). Each change is noted.
    """
    acc: dict[str, Inertial | None] = {}
    for link in part.local:
        inertial = robot.links[link].inertial
        acc[link] = inertial if inertial is not None and inertial.mass > 0.0 else None
    for joint in reversed(part.extras):  # children before their parents
        inertial = acc[joint.child]
        if inertial is None or _is_physical(inertial):
            continue
        moments = _moments(inertial)
        acc[joint.parent] = _combine(acc[joint.parent], _moved(inertial, joint.origin))
        acc[joint.child] = None
        notes.append(
            f"link {joint.child!r}: inertia not physical (principal moments "
            f"{_fmt(moments)} kg m^2, mass {inertial.mass:g} kg): merged into "
            f"{joint.parent!r}, the link it is fixed to (FK is unaffected)"
        )
    root = acc[part.link]
    if root is not None and not _is_physical(root):
        fixed = _repair(root)
        notes.append(
            f"link {part.link!r}: inertia not physical (principal moments "
            f"{_fmt(_moments(root))} kg m^2, mass {root.mass:g} kg): replaced by "
            f"{_fmt(_moments(fixed))} (each at least {_minimum_moment(root.mass):.3g}, a "
            f"{MIN_RADIUS * 100:g} cm sphere of its mass, and A + B >= C; FK is unaffected)"
        )
        acc[part.link] = fixed
    return acc


def _fmt(values: Sequence[float]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"


def _tensor(inertial: Inertial) -> np.ndarray:
    """The inertia tensor about the centre of mass, in the link frame."""
    ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia
    local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    rot = _rotation(inertial.origin.rpy)
    return np.asarray(rot @ local @ rot.T)


def _moments(inertial: Inertial) -> list[float]:
    """Principal moments, ascending [kg m^2]."""
    return [float(v) for v in np.linalg.eigvalsh(_tensor(inertial))]


def _minimum_moment(mass: float) -> float:
    """Smallest principal moment of a repaired body of ``mass`` [kg m^2]."""
    return max(MIN_INERTIA, 0.4 * mass * MIN_RADIUS**2)


def _is_physical(inertial: Inertial) -> bool:
    """Whether MuJoCo accepts the tensor as it is: principal moments at least
    :data:`MIN_INERTIA` that satisfy the triangle inequality (MuJoCo checks it exactly on
    its own eigenvalues: a tensor on the boundary, within rounding, is repaired)."""
    a, b, c = _moments(inertial)
    return a >= MIN_INERTIA and a + b >= c * (1.0 + 1e-12)


def _repair(inertial: Inertial) -> Inertial:
    """The nearest physical tensor with the same principal axes: each moment raised to at
    least :func:`_minimum_moment`, then the two smaller ones raised until ``A + B >= C``
    (the largest moment, which dominates the dynamics, is kept)."""
    values, vectors = np.linalg.eigh(_tensor(inertial))
    a, b, c = np.maximum(values, _minimum_moment(inertial.mass))
    need = c * (1.0 + TRIANGLE_MARGIN) - a - b
    if need > 0.0:
        a, b = a + need / 2.0, b + need / 2.0
    t = vectors @ np.diag([a, b, c]) @ vectors.T
    center = inertial.origin.xyz
    return Inertial(
        Origin(center, (0.0, 0.0, 0.0)),
        inertial.mass,
        (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2]),
    )


def _rotation(rpy: Sequence[float]) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a rotation matrix."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return np.asarray(rz @ ry @ rx)


def _moved(inertial: Inertial, origin: Origin) -> Inertial:
    """``inertial`` of a child link, expressed in its parent's frame (``origin`` is the
    fixed joint's)."""
    rot = _rotation(origin.rpy)
    center = np.array(origin.xyz) + rot @ np.array(inertial.origin.xyz)
    t = rot @ _tensor(inertial) @ rot.T
    return Inertial(
        Origin((float(center[0]), float(center[1]), float(center[2]))),
        inertial.mass,
        (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2]),
    )


def _combine(first: Inertial | None, second: Inertial) -> Inertial:
    """One rigid body of two (same frame): total mass, centre of mass, and inertia about
    it (parallel-axis theorem)."""
    if first is None:
        return second
    mass = first.mass + second.mass
    c1, c2 = np.array(first.origin.xyz), np.array(second.origin.xyz)
    center = (first.mass * c1 + second.mass * c2) / mass
    total = np.zeros((3, 3))
    for part, c in ((first, c1), (second, c2)):
        d = c - center
        total += _tensor(part) + part.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return Inertial(
        Origin((float(center[0]), float(center[1]), float(center[2]))),
        mass,
        (total[0, 0], total[0, 1], total[0, 2], total[1, 1], total[1, 2], total[2, 2]),
    )


def _vec(values: Sequence[float]) -> str:
    return " ".join(format_float(float(v)) for v in values)


def _origin_el(parent: Any, origin: Origin) -> None:
    ET.SubElement(parent, "origin", {"xyz": _vec(origin.xyz), "rpy": _vec(origin.rpy)})


def _inertial_el(link: Any, inertial: Inertial) -> None:
    el = ET.SubElement(link, "inertial")
    _origin_el(el, inertial.origin)
    ET.SubElement(el, "mass", {"value": format_float(inertial.mass)})
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    ET.SubElement(
        el, "inertia", {k: format_float(v) for k, v in zip(keys, inertial.inertia, strict=True)}
    )


def _shape(el: Any, geo: Geometry) -> None:
    if geo.shape == "box":
        el.set("size", _vec(geo.size))
    elif geo.shape == "cylinder":
        el.set("radius", format_float(geo.size[0]))
        el.set("length", format_float(geo.size[1]))
    else:
        el.set("radius", format_float(geo.size[0]))


def _fixed(macro: Any, name: str, parent: str, child: str, joint: UrdfJoint) -> None:
    el = ET.SubElement(macro, "joint", {"name": name, "type": "fixed"})
    ET.SubElement(el, "parent", {"link": parent})
    ET.SubElement(el, "child", {"link": child})
    _origin_el(el, joint.origin)
