"""Composition of expanded module fragments into one URDF.

Each instance's fragment is copied, every name in it prefixed with ``<id>_``, its joints
given the limits and dynamics in effect, and its input link fixed to the parent's output
connector link by a joint named ``<id>_mount``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lxml import etree as ET

from ..errors import AssemblyError
from ..modules.module_info import ActuatorGains, JointLimits
from ..modules.parameters import format_float
from .fragment import Fragment
from .instance import Instance
from .xacro.expansion import Expander


@dataclass(frozen=True)
class JointRecord:
    """An actuated joint of the assembled robot.

    Attributes:
        name: Assembly-wide joint name (``<id>_<local>``).
        instance: Id of the instance that created it.
        type: ``revolute``, ``continuous`` or ``prismatic``.
        limits: Limits in effect.
        actuator: Actuator gains in effect.
    """

    name: str
    instance: str
    type: str
    limits: JointLimits
    actuator: ActuatorGains


@dataclass(frozen=True)
class UrdfModel:
    """A composed URDF and what the next stages need to know about it.

    Attributes:
        text: The URDF document.
        joints: Actuated joints, in assembly order (the order of ``q``).
        links: Every link name.
        base_frame: Root link name.
        ee_frames: End-effector link names, in assembly order.
        colors: RGBA of every visual element, by its name.
    """

    text: str
    joints: tuple[JointRecord, ...]
    links: tuple[str, ...]
    base_frame: str
    ee_frames: tuple[str, ...]
    colors: dict[str, tuple[float, ...]]


def compose(name: str, instances: tuple[Instance, ...], expander: Expander) -> UrdfModel:
    """Expand every instance and join the fragments into one URDF."""
    robot = ET.Element("robot", {"name": name})
    owner: dict[str, str] = {}
    joints: list[JointRecord] = []
    links: list[str] = []
    colors: dict[str, tuple[float, ...]] = {}
    expanded: dict[tuple[str, tuple[tuple[str, str], ...]], Fragment] = {}
    prepared: dict[Any, _Prepared] = {}
    arguments: dict[Any, dict[str, str]] = {}
    by_id = {inst.id: inst for inst in instances}
    for inst in instances:
        args = _arguments(inst, arguments)
        memo = (inst.module.content_hash, tuple(args.items()))
        frag = expanded.get(memo)
        if frag is None:
            frag = expanded[memo] = expander.fragment(inst.module, args)
        p = inst.id + "_"
        names = [p + ln.get("name") for ln in frag.links]
        names += [p + jn.get("name") for jn in frag.joints]
        if inst.parent is not None:
            names.append(p + "mount")
        for full in names:
            other = owner.setdefault(full, inst.id)
            if other != inst.id:
                raise AssemblyError(
                    f"name {full!r} of {inst.id!r} collides with one of {other!r}; choose "
                    "instance ids that are not prefixes of each other"
                )
        # Instances of one expansion with the same joints differ only by their prefix.
        same = (frag.key, str(inst.module.path), inst.joints)
        ready = prepared.get(same)
        if ready is None:
            ready = prepared[same] = _prepare(frag, inst, p)
        element = copy.deepcopy(ready.element)
        nodes = list(element.iter())
        for index, attr, local in ready.renames:
            nodes[index].set(attr, p + local)
        links.extend(names[: len(frag.links)])
        colors.update({p + k: v for k, v in frag.colors.items()})
        robot.extend(list(element))
        if inst.parent is not None:
            parent = by_id[inst.parent]
            conn = parent.module.connector(inst.connector or "")
            child_in = inst.module.input
            if conn is None or child_in is None:
                raise AssemblyError(f"{inst.id!r}: unresolved mount")
            mount = ET.SubElement(robot, "joint", {"name": p + "mount", "type": "fixed"})
            ET.SubElement(mount, "parent", {"link": parent.name(conn.link)})
            ET.SubElement(mount, "child", {"link": inst.name(child_in.link)})
            ET.SubElement(mount, "origin", {"xyz": "0 0 0", "rpy": "0 0 0"})
        joints.extend(
            JointRecord(p + j.name, inst.id, frag.joint_types[j.name], j.limits, j.actuator)
            for j in inst.joints
        )
    text = '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode", pretty_print=True)
    root = instances[0]
    frag0 = next(iter(expanded.values()))
    ee_frames = tuple(inst.name(e) for inst in instances for e in inst.module.end_effectors)
    return UrdfModel(text, tuple(joints), tuple(links), root.name(frag0.root), ee_frames, colors)


def _arguments(inst: Instance, memo: dict[Any, dict[str, str]]) -> dict[str, str]:
    """``inst.xacro_args()``, formatted once per module and parameter values."""
    key = (inst.module.content_hash, inst.params)
    try:
        args = memo.get(key)
    except TypeError:  # a value that cannot be hashed: formatted each time
        return inst.xacro_args()
    if args is None:
        args = memo[key] = inst.xacro_args()
    return args


@dataclass(frozen=True)
class _Prepared:
    """A fragment's elements as an instance takes them, but for the prefix of its names.

    Attributes:
        element: The copy of the fragment's element: mesh files made absolute, the
            instance's limits and dynamics set on its movable joints.
        renames: What the prefix changes: (index of the element in ``element.iter()``,
            attribute, local name), in document order.
    """

    element: Any
    renames: tuple[tuple[int, str, str], ...]


def _prepare(frag: Fragment, inst: Instance, prefix: str) -> _Prepared:
    element = copy.deepcopy(frag.element)
    _resolve_meshes(element, inst.module.path)
    for joint in element.iter("joint"):
        local = joint.get("name", "")
        if local in frag.joint_types:
            info = next(j for j in inst.joints if j.name == local)
            _set_limits(joint, frag.joint_types[local], info.limits, info.actuator, prefix + local)
    renames: list[tuple[int, str, str]] = []
    for index, node in enumerate(element.iter()):
        if node.tag in _NAMED:
            renames.append((index, "name", node.get("name", "")))
        elif node.tag in _LINKED:
            renames.append((index, "link", node.get("link", "")))
    return _Prepared(element, tuple(renames))


_NAMED = frozenset(("link", "joint", "visual", "collision", "material"))
"""Tags of the elements whose ``name`` takes the instance's prefix."""
_LINKED = frozenset(("parent", "child"))
"""Tags of the elements whose ``link`` takes the instance's prefix."""


def _resolve_meshes(element: Any, folder: Path) -> None:
    """Make the relative mesh file names of a module's expansion absolute: a module's
    meshes lie in its own folder (``meshes/arm.stl`` is ``<module folder>/meshes/arm.stl``)."""
    for mesh in element.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str((folder / name).resolve()))


def mesh_files(text: str) -> list[str]:
    """The distinct mesh file names a URDF document refers to, in document order."""
    root = ET.fromstring(text.encode())
    return list(
        dict.fromkeys(m.get("filename", "") for m in root.iter("mesh") if m.get("filename"))
    )


def mesh_file_problem(text: str) -> str | None:
    """What is wrong with the first local mesh file of a URDF document that is not a
    regular file (``"mesh file F: expected a regular file, found a pipe, ..."``), or None.

    MuJoCo, Pinocchio and a copy would wait forever on a named pipe, so every path that
    opens the meshes checks them first.
    """
    import stat

    for name in mesh_files(text):
        if "://" in name:  # package:// and file:// URIs are resolved by others
            continue
        try:
            mode = Path(name).stat().st_mode
        except OSError:
            found = "nothing there"
        else:
            if stat.S_ISREG(mode):
                continue
            found = "a folder" if stat.S_ISDIR(mode) else "a pipe, device or socket"
        return f"mesh file {name}: expected a regular file, found {found}"
    return None


def _set_limits(el: Any, jtype: str, lim: JointLimits, act: ActuatorGains, name: str) -> None:
    """Give joint ``el`` (assembly-wide ``name``) the limits and dynamics in effect."""
    for old in el.findall("limit") + el.findall("dynamics"):
        el.remove(old)
    attrs = {"velocity": format_float(lim.velocity), "effort": format_float(lim.effort)}
    if jtype != "continuous":
        if lim.lower is None or lim.upper is None:
            raise AssemblyError(f"joint {name!r} ({jtype}) needs lower and upper limits")
        attrs = {"lower": format_float(lim.lower), "upper": format_float(lim.upper), **attrs}
    ET.SubElement(el, "limit", attrs)
    ET.SubElement(
        el,
        "dynamics",
        {"damping": format_float(act.damping), "friction": format_float(act.frictionloss)},
    )
