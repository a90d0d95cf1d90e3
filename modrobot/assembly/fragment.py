"""Fragments: the checked expansion of one module instance, with local names.

A fragment is created once per expansion (and cached with it). Creating it checks the
module contract, so that a bad catalog module is reported as such and not as a broken
robot: the macro emits only links, joints and materials; the links form one tree rooted at
the input connector's link; connectors and end effectors name existing links; the movable
joints are exactly those ``module.yaml`` declares. Visual and collision elements are named
(``<link>_visual0``, ...) so that every MuJoCo geom has a name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import CatalogError
from ..modules.module_info import ModuleInfo

MOVABLE = ("revolute", "continuous", "prismatic")
"""URDF joint types that become actuated joints."""

SUPPORTED = (*MOVABLE, "fixed")
RESERVED_LOCAL = ("mount",)
"""Local names the assembler uses itself (``<id>_mount`` joins an instance to its parent)."""

DEFAULT_RGBA = (0.7, 0.7, 0.72, 1.0)


@dataclass(frozen=True)
class Fragment:
    """One module instance's URDF elements, with local (unprefixed) names.

    Attributes:
        element: The ``<robot>`` element holding everything below (lxml); never modified.
        links: ``<link>`` elements, in document order.
        joints: ``<joint>`` elements, in document order; never modified.
        materials: Top-level ``<material>`` elements.
        key: Cache key of the expansion.
        root: Local name of the root link.
        joint_types: Type of each movable joint, by local name.
        colors: RGBA of each visual element, by local name (``<link>_visual<k>``).
    """

    element: Any
    links: tuple[Any, ...]
    joints: tuple[Any, ...]
    materials: tuple[Any, ...]
    key: str
    root: str
    joint_types: dict[str, str]
    colors: dict[str, tuple[float, ...]]


def make_fragment(root_el: Any, key: str, module: ModuleInfo) -> Fragment:
    """Check an expanded ``<robot>`` element against ``module``'s contract; name its geoms.

    Raises:
        CatalogError: The expansion breaks the module contract.
    """
    path = str(module.xacro_path)

    def bad(problem: str) -> CatalogError:
        return CatalogError(path, f"module {module.name!r}: {problem}")

    links, joints, materials = [], [], []
    for el in list(root_el):
        if not isinstance(el.tag, str):
            root_el.remove(el)  # comments, processing instructions
            continue
        if el.tag == "link":
            links.append(el)
        elif el.tag == "joint":
            joints.append(el)
        elif el.tag == "material":
            materials.append(el)
        elif el.tag in ("gazebo", "transmission"):
            root_el.remove(el)
        else:
            raise bad(f"its macro emits <{el.tag}>; a module may emit <link>, <joint>, <material>")

    link_names = [link.get("name", "") for link in links]
    if not link_names:
        raise bad("its macro emits no <link>")
    if len(set(link_names)) != len(link_names):
        raise bad("its macro emits two links with the same name")
    colors: dict[str, tuple[float, ...]] = {}
    for link, name in zip(links, link_names, strict=True):
        if name in RESERVED_LOCAL:
            raise bad(f"link name {name!r} is reserved")
        if len(link.findall("inertial")) > 1:
            raise bad(f"link {name!r} has more than one <inertial>")
        inertial = link.find("inertial")
        if inertial is not None:
            problem = _inertial_problem(inertial)
            if problem:
                raise bad(f"link {name!r}: {problem}")
        _name_geometry(link, name, colors)

    children: dict[str, str] = {}
    joint_names: set[str] = set()
    types: dict[str, str] = {}
    for joint in joints:
        jname = joint.get("name", "")
        jtype = joint.get("type", "")
        if jname in joint_names or jname in RESERVED_LOCAL:
            raise bad(f"joint name {jname!r} is duplicated or reserved")
        joint_names.add(jname)
        if jtype not in SUPPORTED:
            raise bad(f"joint {jname!r} has type {jtype!r}; supported: {', '.join(SUPPORTED)}")
        if joint.find("mimic") is not None:
            raise bad(f"joint {jname!r} uses <mimic>, which modrobot does not support")
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise bad(f"joint {jname!r} needs <parent> and <child>")
        for ln in (parent.get("link", ""), child.get("link", "")):
            if ln not in link_names:
                raise bad(f"joint {jname!r} refers to link {ln!r}, which the macro does not emit")
        cl = child.get("link", "")
        if cl in children:
            raise bad(f"link {cl!r} has two parent joints ({children[cl]!r}, {jname!r})")
        children[cl] = jname
        if jtype in MOVABLE:
            types[jname] = jtype
    roots = [ln for ln in link_names if ln not in children]
    if len(roots) != 1:
        raise bad(f"its links must form one tree; found roots {roots}")
    if module.input is not None and module.input.link != roots[0]:
        raise bad(
            f"the input connector's link {module.input.link!r} must be the root ({roots[0]!r})"
        )
    for conn in module.connectors:
        if conn.link not in link_names:
            raise bad(f"connector {conn.name!r} names link {conn.link!r}, which does not exist")
    for ee in module.end_effectors:
        if ee not in link_names:
            raise bad(f"end effector {ee!r} is not one of its links")
    declared = {j.name for j in module.joints}
    if declared != set(types):
        raise bad(
            f"module.yaml declares joints {sorted(declared)} but the macro's movable joints "
            f"are {sorted(types)}"
        )
    return Fragment(
        root_el, tuple(links), tuple(joints), tuple(materials), key, roots[0], types, colors
    )


def _inertial_problem(inertial: Any) -> str | None:
    """Why an ``<inertial>`` is not physical (mass <= 0, inertia not positive or violating
    the triangle inequality), or ``None``."""
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    try:
        mass = float(mass_el.get("value")) if mass_el is not None else 0.0
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        vals = {k: float(inertia_el.get(k, "0")) if inertia_el is not None else 0.0 for k in keys}
    except (TypeError, ValueError):
        return "mass and inertia must be numbers"
    if not mass > 0:
        return f"mass must be positive, got {mass:g}"
    tensor = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    principal = np.linalg.eigvalsh(tensor)
    if principal[0] <= 0:
        return f"inertia must be positive definite, principal moments {principal.tolist()}"
    a, b, c = principal
    if a + b < c * (1 - 1e-9):
        return f"principal moments {principal.tolist()} violate the triangle inequality"
    return None


def _name_geometry(link: Any, name: str, colors: dict[str, tuple[float, ...]]) -> None:
    counts = {"visual": 0, "collision": 0}
    for el in link:
        if el.tag not in counts:
            continue
        local = f"{name}_{el.tag}{counts[el.tag]}"
        el.set("name", local)
        counts[el.tag] += 1
        if el.tag == "visual":
            rgba: tuple[float, ...] = DEFAULT_RGBA
            color = el.find("material/color")
            if color is not None:
                rgba = _rgba(color.get("rgba", ""))
            colors[local] = rgba


def _rgba(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        return DEFAULT_RGBA
    return values if len(values) == 4 else DEFAULT_RGBA
