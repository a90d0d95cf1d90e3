"""Import a serial chain of an existing URDF as a spec over catalog modules.

Each link of the chain becomes a generated *link module* (in ``<out>/modules/``) that carries
the link's inertial, visual and collision geometry (meshes converted to STL beside it) and,
at its ``out`` connector, the origin of the joint to the next link. Each movable joint
becomes a generic bare joint module (``bare_revolute``, ``bare_continuous``,
``bare_prismatic``) with the joint's axis, limits and dynamics in the spec. Fixed joints
between chain links need no module (the next link mounts on ``out``); fixed side branches
(tool frames, sensor frames) are folded into their link's module as extra frames.

So the spec reads like any other and reconfigures like one: drop a joint (the links join
rigidly), append a tool on the last link's ``tool`` connector, swap a link module for a
generic ``link``. Reassembled, it reproduces the original's forward kinematics at every
imported link; :func:`import_urdf` checks that on random configurations, and builds the
written spec as ``modrobot build`` does, before it reports success: an import that does not
build leaves nothing behind. Inertias MuJoCo refuses are merged into the link they are fixed
to or raised to a physical minimum (:mod:`.link_module`); revolute joints without limits get
[-pi, pi] (:func:`.chain.check_joint`); every change is noted.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from ..._checks import is_identifier
from ..._marked import FolderKind
from ...errors import ModrobotError, UrdfImportError
from .chain import (
    BARE,
    Part,
    check_joint,
    identifier,
    plan_parts,
    select_chain,
    strip_suffix,
    unique,
)
from .link_module import write_link_module
from .model import UrdfJoint, UrdfRobot

if TYPE_CHECKING:
    from ...assembly.assembly import Assembly

FK_TOLERANCE = 1e-9
"""Largest accepted distance between an original link and its imported frame [m]."""

MARKER = ".modrobot-import.json"
"""The file that marks a folder as a modrobot import: format, version, the files written."""

IMPORT = FolderKind(
    MARKER, "modrobot-import", "import", writes=("import.json", "*.yaml", "modules/*")
)
"""Import folders (see :mod:`modrobot._marked`); none is replaced without its marker."""

SERVO_BANDWIDTH = 20.0
"""Natural frequency of the generated position servos at home [rad/s]."""


@dataclass(frozen=True)
class ImportResult:
    """What an import wrote.

    Attributes:
        out_dir: The output folder.
        spec_path: The spec (``<out>/<name>.yaml``).
        modules_dir: The generated link modules (``<out>/modules``).
        report: The content of ``<out>/import.json``: the chain, the name of each original
            link's and joint's counterpart, notes, and the measured FK error.
    """

    out_dir: Path
    spec_path: Path
    modules_dir: Path
    report: dict[str, Any]

    def assembly(self) -> Assembly:
        """The imported robot as an assembly."""
        from ...assembly.assembly import Assembly

        return Assembly.from_yaml(self.spec_path)


def import_urdf(
    urdf: str | Path,
    out_dir: str | Path | None = None,
    *,
    base: str | None = None,
    tip: str | None = None,
    name: str | None = None,
    package_dirs: Sequence[str | Path] = (),
    samples: int = 50,
    seed: int = 0,
) -> ImportResult:
    """Turn the chain ``base`` -> ``tip`` of a URDF into a spec over catalog modules.

    Args:
        urdf: The URDF file.
        out_dir: Output folder (default ``imported/<name>``); replaced as a whole, only if
            empty or an earlier import (holding nothing but what its :data:`MARKER`
            lists); leftovers of interrupted imports beside it are cleaned first.
        base: First link of the chain (default: the root link).
        tip: Last link (default: follow the movable joints down from ``base``; an error
            lists the choices where they branch).
        name: Robot name, the prefix of the generated modules (default: the URDF's).
        package_dirs: Folders holding ROS packages, for ``package://`` mesh URIs.
        samples: Random configurations on which the reassembled FK is checked.
        seed: Random seed of those configurations.

    Raises:
        UrdfImportError: The URDF is malformed, uses an unsupported feature on the chain
            (mimic joints, floating or planar joints, closed loops), a mesh is missing or
            unreadable, or the written spec does not build (nothing is left behind).
        InputFileError, FileTooLargeError: The URDF cannot be read, or holds more than
            10 MB.
    """
    path = Path(urdf)
    robot = UrdfRobot.load(path)
    rname = identifier(name or robot.name, "robot")
    if name is not None and not is_identifier(name):
        raise UrdfImportError(str(path), f"--name: expected an identifier, got {name!r}")
    base_link = robot.link(base, "--base").name if base else robot.root
    chain = select_chain(robot, base_link, tip)
    notes: list[str] = []
    chain = [check_joint(robot, joint, notes) for joint in chain]
    parts, dropped = plan_parts(robot, base_link, chain, rname)
    out = Path(out_dir) if out_dir is not None else Path("imported") / rname

    def refuse(problem: str) -> UrdfImportError:
        return UrdfImportError(str(path), problem)

    # out is replaced only when empty or an earlier import (its marker lists every file);
    # leftovers of interrupted imports are cleaned first (as for builds: modrobot._marked)
    with IMPORT.replacing(out, refuse) as tmp:
        report = _write(robot, parts, dropped, rname, tmp, package_dirs, samples, seed, notes)
        (tmp / "import.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    return ImportResult(out, out / f"{rname}.yaml", out / "modules", report)


# --------------------------------------------------------------------------- writing
def _write(
    robot: UrdfRobot,
    parts: list[Part],
    dropped: list[str],
    rname: str,
    out: Path,
    package_dirs: Sequence[str | Path],
    samples: int,
    seed: int,
    notes: list[str],
) -> dict[str, Any]:
    import pinocchio as pin

    try:
        original = pin.buildModelFromXML(robot.reference_text())
    except (ValueError, RuntimeError) as e:
        raise UrdfImportError(
            str(robot.path), f"Pinocchio cannot read it: {' '.join(str(e).split())}"
        ) from None
    inertia = _joint_inertia(original)
    taken = {p.id for p in parts}
    joint_ids = {
        p.joint.name: unique(identifier(strip_suffix(p.joint.name, "_joint"), "j"), taken)
        for p in parts
        if p.joint is not None and p.joint.type != "fixed"
    }
    meshes = 0
    items: list[Any] = []
    for k, part in enumerate(parts):
        if part.joint is not None and part.joint.type != "fixed":
            items.append(_joint_item(part.joint, joint_ids[part.joint.name], inertia))
        folder = out / "modules" / part.module
        needs_mass = _needs_mass(robot, parts, k)
        meshes += write_link_module(robot, part, folder, package_dirs, notes, needs_mass)
        items.append({"module": part.module, "id": part.id})
    spec = {
        "name": rname,
        "description": f"Imported from {robot.path.name} ({parts[0].link} -> {parts[-1].link}) "
        "by modrobot import-urdf.",
        "catalogs": ["modules"],
        "modules": items,
    }
    spec_path = out / f"{rname}.yaml"
    header = (
        f"# {rname}: imported from {robot.path.name} by `modrobot import-urdf`.\n"
        "# Link modules (meshes, inertia, joint origins) are in modules/; joints are the\n"
        "# catalog's bare joints. Reconfigure it like any spec.\n"
    )
    spec_path.write_text(
        header + yaml.safe_dump(spec, sort_keys=False, default_flow_style=None, width=100),
        encoding="utf-8",
    )
    frames = {link: f"{p.id}_{local}" for p in parts for link, local in p.local.items()}
    joints = {name: f"{ident}_joint" for name, ident in joint_ids.items()}
    _check_build(robot, spec_path)
    errors = _verify(robot, original, spec_path, frames, joints, parts[0].link, samples, seed)
    if dropped:
        notes.append(
            "left out (below movable joints off the chain): " + ", ".join(dict.fromkeys(dropped))
        )
    return {
        "name": rname,
        "source": str(robot.path.resolve()),
        "base": parts[0].link,
        "tip": parts[-1].link,
        "dof": len(joint_ids),
        "links": frames,
        "joints": joints,
        "meshes": meshes,
        "warnings": notes,
        "fk_error": errors[0],
        "fk_rotation_error": errors[1],
        "fk_samples": samples + 1,
    }


def _needs_mass(robot: UrdfRobot, parts: list[Part], k: int) -> bool:
    """Whether part ``k`` starts a moving body (it follows a movable joint) that has no mass:
    none in it nor in the parts fixed to it."""
    joint = parts[k].joint
    if joint is None or joint.type == "fixed":
        return False
    for part in parts[k:]:
        if part is not parts[k] and part.joint is not None and part.joint.type != "fixed":
            break
        for link in part.local:
            inertial = robot.links[link].inertial
            if inertial is not None and inertial.mass > 0:
                return False
    return True


def _joint_inertia(model: Any) -> dict[str, float]:
    """Diagonal of the joint-space inertia matrix at the neutral configuration, by joint."""
    import pinocchio as pin

    data = model.createData()
    mass = pin.crba(model, data, pin.neutral(model))
    return {
        model.names[j]: float(mass[model.joints[j].idx_v, model.joints[j].idx_v])
        for j in range(1, model.njoints)
    }


def _joint_item(joint: UrdfJoint, ident: str, inertia: dict[str, float]) -> dict[str, Any]:
    axis = np.array(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    limits: dict[str, float] = {}
    if joint.type != "continuous":
        limits["lower"] = _num(joint.lower)
        limits["upper"] = _num(joint.upper)
    limits["velocity"] = _num(joint.velocity)
    limits["effort"] = _num(joint.effort)
    moment = max(inertia.get(joint.name, 0.0), 1e-6)
    w = SERVO_BANDWIDTH
    actuator = {
        "kp": _round(moment * w * w),
        "kv": _round(2.0 * moment * w),
        "damping": _num(joint.damping),
        "frictionloss": _num(joint.friction),
    }
    return {
        "module": BARE[joint.type],
        "id": ident,
        "axis": [_num(a) for a in axis],
        "limits": limits,
        "actuator": actuator,
    }


def _num(value: float | None) -> float | int:
    """A number for the spec: integers without a trailing ``.0``."""
    v = float(value or 0.0)
    return int(v) if v.is_integer() and abs(v) < 2**53 else v


def _round(value: float) -> float:
    return float(f"{value:.6g}")


# --------------------------------------------------------------------------- checking
def _check_build(robot: UrdfRobot, spec_path: Path) -> None:
    """Build the written spec as ``modrobot build`` does (xacro, URDF, MuJoCo model and its
    XML, scene), in memory, and check that MuJoCo and Pinocchio agree on it.

    Raises:
        UrdfImportError: It does not build, saying what failed.
    """
    from ...assembly.assembly import Assembly
    from ...assembly.outputs.build import render_outputs
    from ...assembly.outputs.validate import AGREEMENT, cross_check

    try:
        asm = Assembly.from_yaml(spec_path)
        render_outputs(asm)
        worst = cross_check(asm, asm.compile().mj_model, samples=10)
    except ModrobotError as e:
        raise UrdfImportError(
            str(robot.path), f"the imported spec does not build, nothing written: {e}"
        ) from None
    if worst > AGREEMENT:
        raise UrdfImportError(
            str(robot.path),
            f"the imported spec builds, but MuJoCo and Pinocchio disagree on it by {worst:.3g} "
            "m; this is a bug in the importer, please report it",
        )


def _verify(
    robot: UrdfRobot,
    original: Any,
    spec_path: Path,
    frames: dict[str, str],
    joints: dict[str, str],
    base: str,
    samples: int,
    seed: int,
) -> tuple[float, float]:
    """Largest position [m] and rotation-matrix entry differences between every original
    link (relative to ``base``) and its imported frame, over random configurations."""
    import pinocchio as pin

    from ...assembly.assembly import Assembly
    from ...kinematics.model import Kinematics

    asm = Assembly.from_yaml(spec_path)
    kin = Kinematics(asm.urdf)  # not asm.kinematics(): no MuJoCo model of a temporary folder
    data = original.createData()
    order = list(kin.joint_names)
    by_frame = {v: k for k, v in joints.items()}
    names = [by_frame[n] for n in order]
    idx_v = [original.joints[original.getJointId(n)].idx_v for n in names]
    fids = {link: original.getFrameId(link, pin.FrameType.BODY) for link in frames}
    rng = np.random.default_rng(seed)
    worst_p = worst_r = 0.0
    for k in range(samples + 1):
        q = kin.neutral() if k == 0 else kin.random_configuration(rng)
        v = np.zeros(original.nv)
        v[idx_v] = q
        q_orig = pin.integrate(original, pin.neutral(original), v)
        pin.forwardKinematics(original, data, q_orig)
        pin.updateFramePlacements(original, data)
        inv_base = data.oMf[fids[base]].inverse()
        for link, frame in frames.items():
            want = (inv_base * data.oMf[fids[link]]).homogeneous
            got = kin.fk(q, frame)
            worst_p = max(worst_p, float(np.linalg.norm(want[:3, 3] - got[:3, 3])))
            worst_r = max(worst_r, float(np.abs(want[:3, :3] - got[:3, :3]).max()))
    if worst_p > FK_TOLERANCE or worst_r > FK_TOLERANCE:
        raise UrdfImportError(
            str(robot.path),
            f"the reassembled spec misses the original's forward kinematics by {worst_p:.3g} m "
            f"(rotation {worst_r:.3g}); this is a bug in the importer, please report it",
        )
    return worst_p, worst_r
