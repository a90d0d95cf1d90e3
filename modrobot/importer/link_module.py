"""Writing the module folder of one imported link: ``module.yaml``, the xacro macro, and
the link's meshes converted beside them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from lxml import etree as ET

from .._checks import is_identifier
from ..modules.parameters import format_float
from .chain import Part
from .meshes import MESH_SUFFIX, convert_mesh, resolve_uri
from .urdf_model import Geometry, Inertial, Origin, UrdfJoint, UrdfRobot

MIN_MASS = 1e-6
"""Mass given to a moving body that has none (MuJoCo needs one) [kg]."""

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
    for link, local in part.local.items():
        source = robot.links[link]
        el = ET.SubElement(macro, "link", {"name": local})
        inertial = _physical(source.inertial, link, notes)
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
                    color = convert_mesh(src, folder / rel, robot.path, geo.line)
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
        _inertial_el(el, Inertial(Origin(), MIN_MASS, (1e-9, 0.0, 0.0, 1e-9, 0.0, 1e-9)))
        notes.append(
            f"link {part.link!r} moves but has no mass: given {MIN_MASS:g} kg so that MuJoCo "
            "accepts it (FK is unaffected)"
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


def _physical(inertial: Inertial | None, link: str, notes: list[str]) -> Inertial | None:
    """The inertial to write: none for a massless link; a non-physical inertia tensor
    replaced by the nearest physical one (noted)."""
    if inertial is None or inertial.mass <= 0.0:
        return None
    ixx, ixy, ixz, iyy, iyz, izz = inertial.inertia
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    values, vectors = np.linalg.eigh(tensor)
    fixed = np.maximum(values, max(float(values.max()), 1e-12) * 1e-6)
    for i in range(3):  # triangle inequality: each moment at most the sum of the others
        others = fixed.sum() - fixed[i]
        fixed[i] = min(fixed[i], others)
    if np.allclose(fixed, values, rtol=1e-9, atol=0.0):
        return inertial
    t = vectors @ np.diag(fixed) @ vectors.T
    notes.append(
        f"link {link!r}: inertia not physical (principal moments {values.tolist()}), "
        f"replaced by the nearest physical one (FK is unaffected)"
    )
    return Inertial(
        inertial.origin, inertial.mass, (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2])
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
