"""A URDF document read into typed values: links, joints, and the chain between two links.

Only what an import needs is kept: inertials, visual and collision geometry (primitives and
meshes, with colours), joint origins, axes, limits and dynamics. The document must describe
a tree (one root, one parent joint per link); closed loops and unknown joint types are
errors, with the file and line.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from lxml import etree as ET

from ..._files import read_bounded
from ...errors import UrdfImportError, did_you_mean

URDF_LIMIT = 10_000_000
"""Largest URDF file read [bytes]."""

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
"""URDF joint types an import supports."""

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Origin:
    """A URDF ``<origin>``: translation [m] and roll-pitch-yaw [rad] (fixed axes)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Geometry:
    """A ``<visual>`` or ``<collision>`` element.

    Attributes:
        tag: ``visual`` or ``collision``.
        origin: Pose in the link frame.
        shape: ``box``, ``cylinder``, ``sphere`` or ``mesh``.
        size: Box size (3), cylinder (radius, length), sphere (radius,) [m]; mesh scale.
        filename: Mesh URI as written (meshes only).
        rgba: Colour, if the URDF gives one.
        line: Line in the URDF file.
    """

    tag: str
    origin: Origin
    shape: str
    size: tuple[float, ...]
    filename: str | None = None
    rgba: tuple[float, ...] | None = None
    line: int | None = None


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``: mass [kg], centre and axes, inertia about the centre
    [kg m^2] as (ixx, ixy, ixz, iyy, iyz, izz)."""

    origin: Origin
    mass: float
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class UrdfLink:
    """A ``<link>``."""

    name: str
    inertial: Inertial | None
    geometry: tuple[Geometry, ...]
    line: int | None = None


@dataclass(frozen=True)
class UrdfJoint:
    """A ``<joint>``; limits are ``None`` where the URDF gives none."""

    name: str
    type: str
    parent: str
    child: str
    origin: Origin
    axis: Vec3
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    damping: float
    friction: float
    mimic: str | None
    line: int | None = None


@dataclass(frozen=True)
class UrdfRobot:
    """A parsed URDF document (a tree of links and joints)."""

    name: str
    path: Path
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]
    parent_of: dict[str, UrdfJoint] = field(repr=False)
    """The joint whose child is each link (the root has none)."""
    text: bytes = field(default=b"", repr=False)
    """The document as read (at most :data:`URDF_LIMIT` bytes)."""

    @property
    def root(self) -> str:
        """The root link."""
        return next(name for name in self.links if name not in self.parent_of)

    def children(self, link: str) -> list[UrdfJoint]:
        """The joints whose parent is ``link``, in document order."""
        return [j for j in self.joints.values() if j.parent == link]

    def link(self, name: str, what: str) -> UrdfLink:
        """The link ``name``; an unknown name is an error suggesting the nearest one."""
        found = self.links.get(name)
        if found is None:
            listed = ", ".join(list(self.links)[:12])
            raise UrdfImportError(
                str(self.path),
                f"{what}: no link {name!r}{did_you_mean(name, self.links)} (links: {listed})",
            )
        return found

    def path_between(self, base: str, tip: str) -> list[UrdfJoint]:
        """The joints from ``base`` down to ``tip``, in order.

        Raises:
            UrdfImportError: ``tip`` is not below ``base``.
        """
        out: list[UrdfJoint] = []
        link = tip
        while link != base:
            joint = self.parent_of.get(link)
            if joint is None:
                raise UrdfImportError(
                    str(self.path), f"--tip {tip!r} is not below --base {base!r} in the tree"
                )
            out.append(joint)
            link = joint.parent
        return out[::-1]

    def subtree(self, link: str) -> Iterator[UrdfJoint]:
        """Every joint below ``link``, depth first."""
        for joint in self.children(link):
            yield joint
            yield from self.subtree(joint.child)

    def reference_text(self) -> str:
        """The document for Pinocchio (urdfdom): as read, except that every movable joint
        without a ``<limit>`` (or without its ``effort``/``velocity``) gets one of zeros,
        which urdfdom requires and forward kinematics does not depend on."""
        parser = ET.XMLParser(remove_comments=True, resolve_entities=False, no_network=True)
        root = ET.fromstring(self.text, parser)
        for el in root.findall("joint"):
            if el.get("type") not in ("revolute", "prismatic", "continuous"):
                continue
            limit = el.find("limit")
            if limit is None:
                limit = ET.SubElement(el, "limit")
            for key in ("effort", "velocity"):
                if limit.get(key) is None:
                    limit.set(key, "0")
        return str(ET.tostring(root, encoding="unicode"))

    @classmethod
    def load(cls, path: str | Path) -> UrdfRobot:
        """Read and check a URDF file.

        Raises:
            UrdfImportError: Malformed, or not a tree.
            InputFileError: The file cannot be read.
            FileTooLargeError: It holds more than :data:`URDF_LIMIT` bytes.
        """
        path = Path(path)
        text = read_bounded(path, URDF_LIMIT, "URDF")  # InputFileError, FileTooLargeError
        parser = ET.XMLParser(remove_comments=True, resolve_entities=False, no_network=True)
        try:
            root = ET.fromstring(text, parser, base_url=str(path))
        except ET.XMLSyntaxError as e:
            raise UrdfImportError(str(path), f"not valid XML: {e.msg}", e.lineno) from None
        if root is None:
            raise UrdfImportError(str(path), "not valid XML: the document is empty")
        return replace(_parse(root, path), text=text)


def _parse(root: Any, path: Path) -> UrdfRobot:
    where = str(path)
    if root.tag != "robot":
        raise UrdfImportError(where, f"expected a <robot> document, got <{root.tag}>")
    colors = {
        m.get("name"): _rgba(m, where)
        for m in root.findall("material")
        if m.get("name") and m.find("color") is not None
    }
    links: dict[str, UrdfLink] = {}
    for el in root.findall("link"):
        name = _name(el, where)
        if name in links:
            raise UrdfImportError(where, f"two links named {name!r}", el.sourceline)
        links[name] = UrdfLink(
            name, _inertial(el, where), _geometry(el, where, colors), el.sourceline
        )
    if not links:
        raise UrdfImportError(where, "the robot has no <link>")
    joints: dict[str, UrdfJoint] = {}
    parent_of: dict[str, UrdfJoint] = {}
    for el in root.findall("joint"):
        joint = _joint(el, where)
        if joint.name in joints:
            raise UrdfImportError(where, f"two joints named {joint.name!r}", el.sourceline)
        for end, name in (("parent", joint.parent), ("child", joint.child)):
            if name not in links:
                raise UrdfImportError(
                    where,
                    f"joint {joint.name!r}: {end} link {name!r} does not exist"
                    f"{did_you_mean(name, links)}",
                    el.sourceline,
                )
        if joint.child in parent_of:
            raise UrdfImportError(
                where,
                f"link {joint.child!r} is the child of joints {parent_of[joint.child].name!r} "
                f"and {joint.name!r}: closed kinematic loops are not supported (a URDF "
                "describes a tree)",
                el.sourceline,
            )
        joints[joint.name] = joint
        parent_of[joint.child] = joint
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        problem = (
            "no root link: the joints form a closed loop, which is not supported"
            if not roots
            else f"several root links ({', '.join(roots[:6])}); a robot has one"
        )
        raise UrdfImportError(where, problem)
    name = root.get("name") or path.stem
    return UrdfRobot(name, path, links, joints, parent_of)


def _name(el: Any, where: str) -> str:
    name = el.get("name")
    if not name:
        raise UrdfImportError(where, f"<{el.tag}> without a name", el.sourceline)
    return str(name)


def _floats(
    el: Any, attr: str, count: int, where: str, default: str | None = None
) -> tuple[float, ...]:
    text = el.get(attr, default) if el is not None else default
    if text is None:
        raise UrdfImportError(where, f"<{el.tag}> needs {attr!r}", el.sourceline)
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        line = el.sourceline if el is not None else None
        raise UrdfImportError(
            where, f"<{el.tag} {attr}=...>: expected {count} finite numbers, got {text!r}", line
        )
    return values


def _number(el: Any, attr: str, where: str) -> float | None:
    if el is None or el.get(attr) is None:
        return None
    return _floats(el, attr, 1, where)[0]


def _origin(el: Any, where: str) -> Origin:
    origin = el.find("origin")
    if origin is None:
        return Origin()
    xyz = _floats(origin, "xyz", 3, where, "0 0 0")
    rpy = _floats(origin, "rpy", 3, where, "0 0 0")
    return Origin((xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2]))


def _inertial(link: Any, where: str) -> Inertial | None:
    el = link.find("inertial")
    if el is None:
        return None
    mass_el, inertia_el = el.find("mass"), el.find("inertia")
    mass = _number(mass_el, "value", where) or 0.0
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    values = tuple(_number(inertia_el, k, where) or 0.0 for k in keys)
    return Inertial(_origin(el, where), mass, values)  # type: ignore[arg-type]


def _rgba(material: Any, where: str) -> tuple[float, ...] | None:
    color = material.find("color")
    if color is None:
        return None
    return _floats(color, "rgba", 4, where)


def _geometry(link: Any, where: str, colors: dict[str, Any]) -> tuple[Geometry, ...]:
    out = []
    for el in link:
        if el.tag not in ("visual", "collision"):
            continue
        geo = el.find("geometry")
        shape = geo[0] if geo is not None and len(geo) else None
        if shape is None:
            raise UrdfImportError(where, f"<{el.tag}> without a geometry", el.sourceline)
        rgba = None
        material = el.find("material")
        if material is not None:
            rgba = _rgba(material, where) or colors.get(material.get("name"))
        if shape.tag == "box":
            size = _floats(shape, "size", 3, where)
        elif shape.tag == "cylinder":
            size = (_floats(shape, "radius", 1, where)[0], _floats(shape, "length", 1, where)[0])
        elif shape.tag == "sphere":
            size = _floats(shape, "radius", 1, where)
        elif shape.tag == "mesh":
            scale = shape.get("scale", "1 1 1")
            size = _floats(shape, "scale", 3, where, scale)
            filename = shape.get("filename")
            if not filename:
                raise UrdfImportError(where, "<mesh> without a filename", shape.sourceline)
            out.append(
                Geometry(el.tag, _origin(el, where), "mesh", size, filename, rgba, el.sourceline)
            )
            continue
        else:
            raise UrdfImportError(
                where,
                f"unsupported geometry <{shape.tag}> in link {link.get('name')!r}",
                shape.sourceline,
            )
        out.append(Geometry(el.tag, _origin(el, where), shape.tag, size, None, rgba, el.sourceline))
    return tuple(out)


def _joint(el: Any, where: str) -> UrdfJoint:
    name = _name(el, where)
    jtype = el.get("type", "")
    if jtype not in JOINT_TYPES:
        hint = (
            "; floating and planar joints join free bodies: choose --base below them"
            if jtype in ("floating", "planar")
            else ""
        )
        raise UrdfImportError(
            where,
            f"joint {name!r} has type {jtype!r}; supported: {', '.join(JOINT_TYPES)}{hint}",
            el.sourceline,
        )
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise UrdfImportError(
            where, f"joint {name!r} needs <parent> and <child> links", el.sourceline
        )
    axis_el = el.find("axis")
    axis = _floats(axis_el, "xyz", 3, where, "1 0 0") if axis_el is not None else (1.0, 0.0, 0.0)
    limit, dynamics, mimic = el.find("limit"), el.find("dynamics"), el.find("mimic")
    return UrdfJoint(
        name=name,
        type=jtype,
        parent=str(parent.get("link")),
        child=str(child.get("link")),
        origin=_origin(el, where),
        axis=(axis[0], axis[1], axis[2]),
        lower=_number(limit, "lower", where),
        upper=_number(limit, "upper", where),
        velocity=_number(limit, "velocity", where),
        effort=_number(limit, "effort", where),
        damping=_number(dynamics, "damping", where) or 0.0,
        friction=_number(dynamics, "friction", where) or 0.0,
        mimic=None if mimic is None else str(mimic.get("joint", "?")),
        line=el.sourceline,
    )
