"""The chain of a URDF to import, and the module each of its links becomes."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ...errors import UrdfImportError
from .model import UrdfJoint, UrdfRobot

BARE = {"revolute": "bare_revolute", "continuous": "bare_continuous", "prismatic": "bare_prismatic"}
"""The catalog module of each movable URDF joint type."""

_RESERVED = {"link", "out", "in", "mount"}
"""Local names a link module uses itself."""


@dataclass
class Part:
    """One link of the chain and what its generated module holds.

    Attributes:
        link: The original link.
        id: Instance id in the spec.
        module: Name of the generated module.
        kind: ``base``, ``link`` or ``tool``.
        joint: The joint from the previous link of the chain (``None`` for the base).
        next: The joint to the next link of the chain (``None`` for the tip).
        extras: Fixed side branches folded into the module, parents first.
        local: Local name, in the module, of each original link it holds.
    """

    link: str
    id: str
    module: str
    kind: str
    joint: UrdfJoint | None
    next: UrdfJoint | None
    extras: list[UrdfJoint]
    local: dict[str, str]


def _moves(robot: UrdfRobot, joint: UrdfJoint) -> bool:
    """Whether ``joint`` or a joint below it is movable."""
    return joint.type != "fixed" or any(j.type != "fixed" for j in robot.subtree(joint.child))


def select_chain(robot: UrdfRobot, base: str, tip: str | None) -> list[UrdfJoint]:
    if tip is not None:
        chain = robot.path_between(base, robot.link(tip, "--tip").name)
    else:
        chain, link = [], base
        while True:
            branches = [j for j in robot.children(link) if _moves(robot, j)]
            if not branches:
                break
            if len(branches) > 1:
                leaves = [
                    j.child
                    for b in branches
                    for j in [b, *robot.subtree(b.child)]
                    if not robot.children(j.child)
                ]
                raise UrdfImportError(
                    str(robot.path),
                    f"the robot branches at link {link!r} (joints "
                    f"{', '.join(repr(b.name) for b in branches)}); choose the chain's last "
                    f"link with --tip (leaves: {', '.join(leaves)})",
                )
            chain.append(branches[0])
            link = branches[0].child
    if not any(j.type != "fixed" for j in chain):
        raise UrdfImportError(
            str(robot.path),
            f"the chain from {base!r} to {chain[-1].child if chain else base!r} has no movable "
            "joint; choose --base and --tip around some",
        )
    return chain


LIMITLESS_RANGE = (-math.pi, math.pi)
"""Range assumed for a revolute joint whose URDF gives no ``lower``/``upper`` (or both 0,
urdfdom's default) [rad]: one full turn, every pose of the link."""


def check_joint(robot: UrdfRobot, joint: UrdfJoint, notes: list[str]) -> UrdfJoint:
    """The joint to import: checked, with the limits a URDF leaves out filled in (noted).

    A revolute joint without ``lower``/``upper`` (or with both 0, which is what urdfdom
    reads from a missing ``<limit>``) gets :data:`LIMITLESS_RANGE`; a movable joint without
    ``velocity``/``effort`` (or 0) gets those of its bare joint module, the catalog's
    largest.
    """
    where = str(robot.path)
    if joint.mimic is not None:
        raise UrdfImportError(
            where,
            f"joint {joint.name!r} mimics {joint.mimic!r}: mimic joints are not supported; "
            "choose a --tip whose chain has none",
            joint.line,
        )
    if joint.type == "fixed":
        return joint
    if not any(abs(a) > 0 for a in joint.axis):
        raise UrdfImportError(where, f"joint {joint.name!r} has a zero axis", joint.line)
    from ...modules.catalog import Catalog

    module = BARE[joint.type]
    hw = Catalog.default().get(module).joints[0].limits
    if joint.type == "prismatic" and (joint.lower is None or joint.upper is None):
        raise UrdfImportError(
            where, f"joint {joint.name!r} (prismatic) has no lower/upper limit", joint.line
        )
    if joint.type == "revolute" and (
        joint.lower is None or joint.upper is None or joint.lower == joint.upper == 0.0
    ):
        joint = replace(joint, lower=LIMITLESS_RANGE[0], upper=LIMITLESS_RANGE[1])
        notes.append(
            f"joint {joint.name!r} (revolute) has no lower/upper limit: assumed [-pi, pi] "
            "(one full turn)"
        )
    unset = [k for k in ("velocity", "effort") if not getattr(joint, k)]
    if unset:
        joint = replace(joint, **{k: getattr(hw, k) for k in unset})
        notes.append(
            f"joint {joint.name!r} has no {'/'.join(unset)} limit: assumed "
            + ", ".join(f"{k} {getattr(hw, k):g}" for k in unset)
            + f" (the most {module!r} allows)"
        )
    for key, value, bound, beyond in (
        ("lower", joint.lower, hw.lower, lambda v, b: v < b),
        ("upper", joint.upper, hw.upper, lambda v, b: v > b),
        ("velocity", joint.velocity, hw.velocity, lambda v, b: v > b),
        ("effort", joint.effort, hw.effort, lambda v, b: v > b),
    ):
        if value is not None and bound is not None and beyond(value, bound):
            raise UrdfImportError(
                where,
                f"joint {joint.name!r}: {key} limit {value:g} is beyond what {module!r} "
                f"supports ({bound:g})",
                joint.line,
            )
    lower, upper = joint.lower, joint.upper
    if joint.type != "continuous" and lower is not None and upper is not None and lower >= upper:
        raise UrdfImportError(
            where,
            f"joint {joint.name!r}: lower limit {lower:g} is not below upper {upper:g}",
            joint.line,
        )
    return joint


def identifier(text: str, fallback: str) -> str:
    out = "".join(c if c.isascii() and (c.isalnum() or c == "_") else "_" for c in text)
    out = out.strip("_") or fallback
    return out if not out[0].isdigit() else f"{fallback}_{out}"


def plan_parts(
    robot: UrdfRobot, base: str, chain: list[UrdfJoint], rname: str
) -> tuple[list[Part], list[str]]:
    """The modules to generate, and the names of the links left out (below movable joints
    off the chain)."""
    links = [base] + [j.child for j in chain]
    on_chain = {j.name for j in chain}
    parts: list[Part] = []
    dropped: list[str] = []
    taken: set[str] = set()
    for k, link in enumerate(links):
        extras: list[UrdfJoint] = []
        stack = [j for j in robot.children(link) if j.name not in on_chain]
        while stack:
            joint = stack.pop(0)
            if joint.type == "fixed":
                extras.append(joint)
                stack.extend(robot.children(joint.child))
            else:
                dropped.append(joint.child)
                dropped.extend(j.child for j in robot.subtree(joint.child))
        local = {link: "link"}
        for joint in extras:
            name = identifier(joint.child, "frame")
            while name in _RESERVED or name in local.values():
                name = f"x_{name}"
            local[joint.child] = name
        ident = identifier(strip_suffix(link, "_link"), f"l{k}")
        clash = {
            identifier(strip_suffix(j.name, "_joint"), "j") for j in chain if j.type != "fixed"
        }
        if ident in clash:  # the joint keeps the short id; the link its full name
            ident = identifier(link, f"l{k}")
        ident = unique(ident, taken)
        kind = "base" if k == 0 else ("tool" if k == len(links) - 1 else "link")
        parts.append(
            Part(
                link=link,
                id=ident,
                module=f"{rname}_{identifier(link, f'l{k}')}",
                kind=kind,
                joint=chain[k - 1] if k else None,
                next=chain[k] if k < len(chain) else None,
                extras=extras,
                local=local,
            )
        )
    return parts, dropped


def strip_suffix(name: str, suffix: str) -> str:
    return name[: -len(suffix)] if name.endswith(suffix) and len(name) > len(suffix) else name


def unique(ident: str, taken: set[str]) -> str:
    out, n = ident, 2
    while out in taken:
        out, n = f"{ident}{n}", n + 1
    taken.add(out)
    return out
