"""MoveIt planning groups of an assembly: an arm per chain (one per branch of a tree) and an
end effector at the end of each, read from the composed URDF and the module kinds.

The end effector of a branch is the run of ``tool`` modules at its end (a flange, a
gripper on a flange): its group holds their links and joints (a gripper's fingers), its
parent link is the link the first of them is mounted on, and the branch's arm is the chain
of joints from the root to that link, as the MoveIt Setup Assistant's Panda example has it
(arm ``panda_link0`` to ``panda_link8``, hand on ``panda_link8``). An end-effector frame
that no tool module holds is an end effector alone, on its parent link. Branches that end
on the same link share their arm; frames with no joint before them (a chassis frame) have
none.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from lxml import etree as ET

if TYPE_CHECKING:
    from ...assembly import Assembly

MOVABLE = ("revolute", "continuous", "prismatic")
"""URDF joint types that move (the others are fixed)."""


@dataclass(frozen=True)
class UrdfTree:
    """The link tree of a URDF.

    Attributes:
        root: The root link.
        links: Every link, in document order.
        parent: For each link but the root: its parent joint and the joint's parent link.
        types: Each joint's type.
    """

    root: str
    links: tuple[str, ...]
    parent: dict[str, tuple[str, str]]
    types: dict[str, str]

    @classmethod
    def parse(cls, urdf: str) -> UrdfTree:
        """The tree of a URDF document (modrobot's own output: one root; top-level links
        and joints only)."""
        root = ET.fromstring(urdf.encode(), ET.XMLParser(huge_tree=True))
        links = tuple(str(el.get("name")) for el in root.findall("link"))
        parent: dict[str, tuple[str, str]] = {}
        types: dict[str, str] = {}
        for el in root.findall("joint"):  # not those of ros2_control
            name = str(el.get("name"))
            types[name] = str(el.get("type"))
            parent[str(el.find("child").get("link"))] = (name, str(el.find("parent").get("link")))
        roots = [link for link in links if link not in parent]
        return cls(roots[0], links, parent, types)

    def path(self, link: str) -> list[str]:
        """The joints from the root to ``link``, root first."""
        joints: list[str] = []
        while link in self.parent:
            joint, link = self.parent[link]
            joints.append(joint)
        return joints[::-1]

    def movable_path(self, link: str) -> tuple[str, ...]:
        """The moving joints from the root to ``link``, root first."""
        return tuple(j for j in self.path(link) if self.types[j] in MOVABLE)

    def child_links(self) -> dict[str, list[str]]:
        """The child links of each link."""
        children: dict[str, list[str]] = {link: [] for link in self.links}
        for child, (_, parent) in self.parent.items():
            children[parent].append(child)
        return children


@dataclass(frozen=True)
class Arm:
    """A planning group: the chain from ``base_link`` to ``tip_link``.

    Attributes:
        name: Group name (``arm`` for a robot with one; ``<tool id>_arm`` otherwise).
        base_link: First link of the chain (the robot's root).
        tip_link: Last link of the chain.
        joints: Its moving joints, root first.
    """

    name: str
    base_link: str
    tip_link: str
    joints: tuple[str, ...]


@dataclass(frozen=True)
class EndEffector:
    """An end effector and its planning group.

    Attributes:
        name: End-effector and group name (the first tool module's instance id).
        parent_link: The link it is mounted on.
        parent_group: The arm that carries it (``None`` when no joint moves it).
        links: The links of its group.
        joints: Its moving joints (a gripper's fingers), in assembly order.
    """

    name: str
    parent_link: str
    parent_group: str | None
    links: tuple[str, ...]
    joints: tuple[str, ...]


@dataclass(frozen=True)
class Groups:
    """The planning groups of a robot.

    Attributes:
        arms: One per branch with joints, in end-effector order.
        end_effectors: One per branch, in end-effector order.
        arm_joints: Every moving joint not in an end effector, in assembly order (the
            joints of the arm's trajectory controller).
    """

    arms: tuple[Arm, ...]
    end_effectors: tuple[EndEffector, ...]
    arm_joints: tuple[str, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """Every group name: the arms', then the end effectors'."""
        return tuple(a.name for a in self.arms) + tuple(e.name for e in self.end_effectors)


def owner(link: str, ids: list[str]) -> str | None:
    """The instance that created ``link``: the longest id that prefixes it as ``<id>_``."""
    found = [i for i in ids if link.startswith(f"{i}_")]
    return max(found, key=len) if found else None


def planning_groups(asm: Assembly, tree: UrdfTree) -> Groups:
    """The arms and end effectors of ``asm``, whose composed URDF is ``tree``."""
    by_id = {inst.id: inst for inst in asm.instances}
    ids = list(by_id)
    order = {name: i for i, name in enumerate(asm.joint_names)}
    owners = {link: owner(link, ids) for link in tree.links}

    def below(top: str) -> set[str]:  # instances mounted on top, directly or not, and top
        found = {top}
        for inst in asm.instances:  # base first: parents come before their children
            if inst.parent in found:
                found.add(inst.id)
        return found

    tips: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {}  # ee -> parts
    for frame in asm.ee_frames:
        inst = by_id.get(owners.get(frame) or "")
        if inst is not None and inst.module.kind == "tool":
            top = inst
            while top.parent is not None and by_id[top.parent].module.kind == "tool":
                top = by_id[top.parent]
            name = top.id
            inputs = [c.link for c in top.module.connectors if c.role == "input"]
            mount = tree.parent.get(top.name(inputs[0])) if inputs else None
            members = below(top.id)
            links = tuple(link for link in tree.links if owners[link] in members)
            parent_link = mount[1] if mount is not None else links[0]
        else:
            name, links = frame, (frame,)
            parent_link = tree.parent[frame][1] if frame in tree.parent else frame
        if name not in tips:
            tips[name] = (parent_link, links, _joints_in(tree, links, order))

    arms: dict[str, Arm] = {}  # by tip link
    ees: list[EndEffector] = []
    raw_arms = {n: tree.movable_path(parts[0]) for n, parts in tips.items()}
    single = len({tips[n][0] for n, js in raw_arms.items() if js}) == 1
    taken: set[str] = set()
    for name, (parent_link, links, moving) in tips.items():
        joints = raw_arms[name]
        group = None
        if joints:
            arm = arms.get(parent_link)
            if arm is None:
                arm_name = _unique("arm" if single else f"{name}_arm", taken)
                arm = Arm(arm_name, tree.root, parent_link, joints)
                arms[parent_link] = arm
            group = arm.name
        ees.append(EndEffector(_unique(name, taken), parent_link, group, links, moving))
    in_ee = {j for e in ees for j in e.joints}
    arm_joints = tuple(j for j in asm.joint_names if j not in in_ee)
    return Groups(tuple(arms.values()), tuple(ees), arm_joints)


def _joints_in(tree: UrdfTree, links: tuple[str, ...], order: dict[str, int]) -> tuple[str, ...]:
    """The moving joints whose child link is one of ``links``, in assembly order."""
    chosen = set(links)
    found = [
        joint
        for child, (joint, _) in tree.parent.items()
        if child in chosen and tree.types[joint] in MOVABLE
    ]
    return tuple(sorted(found, key=lambda j: order.get(j, len(order))))


def _unique(name: str, taken: set[str]) -> str:
    """``name``, or ``name_2``, ``name_3``, ... when taken; marks it taken."""
    chosen, n = name, 1
    while chosen in taken:
        n += 1
        chosen = f"{name}_{n}"
    taken.add(chosen)
    return chosen
