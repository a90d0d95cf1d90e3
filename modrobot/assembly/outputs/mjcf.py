"""MuJoCo models built from the composed URDF: the robot (``robot.xml``) and its scene.

MuJoCo's URDF import fuses fixed links away and adds no actuators, so this module adds, on
the imported :class:`mujoco.MjSpec`: a site at every end-effector frame (it survives the
fusion), one position actuator per joint (named after it, ``ctrlrange`` = joint range, the
module's ``kp``), the joints' armature, colours and geom groups (visual 2, collision 3),
the simulation options, and a ``home`` keyframe.

MuJoCo's XML writer keeps 6 significant digits; :func:`full_precision` rewrites every
number that matters in the written XML from the compiled model, so ``robot.xml`` loads
into the same model to ~1e-15.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from lxml import etree as ET

from ...errors import BuildError
from ...modules.parameters import format_float
from ..urdf import UrdfModel, mesh_file_problem

TIMESTEP = 0.002
"""Physics time step [s]."""

COLLISION_RGBA = (0.6, 0.2, 0.9, 0.35)
VISUAL_GROUP = 2
COLLISION_GROUP = 3
_IMPORT_OPTIONS = (
    '<mujoco><compiler discardvisual="false" fusestatic="true" strippath="false"'
    ' balanceinertia="false"/></mujoco>'
)


def _warn_on_stderr(message: str) -> None:
    sys.stderr.write(f"MuJoCo warning: {message.strip()}\n")


def route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings (an unstable simulation, ...) to stderr.

    MuJoCo's default handler prints them to stdout and appends them to ``MUJOCO_LOG.TXT``
    in the working folder; this one leaves no file behind and keeps stdout (``--json``)
    clean. A handler installed before (``mujoco.set_mju_user_warning``) is kept.
    """
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_warn_on_stderr)


route_mujoco_warnings()


@dataclass(frozen=True)
class SimOptions:
    """Simulation settings of the generated MuJoCo model.

    Attributes:
        timestep: Physics step [s].
        integrator: MuJoCo integrator name.
        self_collision: Whether the robot's links collide with each other (they always
            collide with the floor and other scene objects).
        gravity_compensation: Cancel gravity on every link (MuJoCo's ``gravcomp``), as a
            real arm's controller does, so position servos hold their targets.
        compensation_by_actuators: Let the joints' actuators produce that compensation
            (MuJoCo's joint ``actuatorgravcomp``): it is then part of the actuator force,
            and the joint's force limit (``actuatorfrcrange``, the module's effort) bounds
            servo and compensation together, as on a real arm whose controller sends
            gravity torques as feed-forward. Off: the compensation is a passive force,
            outside the limit.
    """

    timestep: float = TIMESTEP
    integrator: str = "implicitfast"
    self_collision: bool = False
    gravity_compensation: bool = True
    compensation_by_actuators: bool = False


def robot_spec(
    urdf: UrdfModel,
    home: Sequence[float] | np.ndarray,
    options: SimOptions,
    modules: Mapping[str, str] | None = None,
) -> mujoco.MjSpec:
    """The robot as an :class:`mujoco.MjSpec`, ready to compile or write.

    Args:
        urdf: The composed URDF.
        home: The home configuration (the ``home`` keyframe).
        options: Simulation settings.
        modules: Module name of each instance id, for error messages.

    Raises:
        BuildError: MuJoCo rejects the URDF, or a moving part has no mass (two bare
            joints next to each other); the message names the instances.
    """
    problem = mesh_file_problem(urdf.text)
    if problem is not None:  # before MuJoCo opens it (it would wait on a pipe forever)
        raise BuildError(problem)
    text = urdf.text.replace("</robot>", _IMPORT_OPTIONS + "</robot>", 1)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as e:
        raise BuildError(
            f"MuJoCo rejected the generated URDF: {' '.join(str(e).split())}"
        ) from None
    _check_moving_masses(spec, urdf, modules or {})
    spec.option.timestep = options.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{options.integrator.upper()}")
    for geom in spec.geoms:
        rgba = urdf.colors.get(geom.name)
        if rgba is not None:
            geom.rgba = rgba
            geom.group = VISUAL_GROUP
            geom.contype = 0
            geom.conaffinity = 0
        else:
            geom.rgba = COLLISION_RGBA
            geom.group = COLLISION_GROUP
            geom.contype = 1
            geom.conaffinity = 1 if options.self_collision else 0
    if options.gravity_compensation:
        for body in spec.bodies:
            if body.name != "world":
                body.gravcomp = 1.0
    for rec in urdf.joints:
        joint = spec.joint(rec.name)
        joint.armature = rec.actuator.armature
        damping = np.zeros_like(np.atleast_1d(joint.damping), dtype=float)
        damping[0] = rec.actuator.damping
        joint.damping = damping if np.ndim(joint.damping) else float(damping[0])
        joint.frictionloss = rec.actuator.frictionloss
        if options.gravity_compensation and options.compensation_by_actuators:
            joint.actgravcomp = True
        act = spec.add_actuator()
        act.name = rec.name
        act.target = rec.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=rec.actuator.kp, kv=rec.actuator.kv)
        if rec.limits.lower is not None and rec.limits.upper is not None:
            act.ctrlrange = (rec.limits.lower, rec.limits.upper)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for frame in urdf.ee_frames:
        body = spec.body(frame)
        if body is None:
            raise BuildError(f"end-effector link {frame!r} missing from the MuJoCo import")
        site = body.add_site()
        site.name = frame
        site.size = (0.006, 0.006, 0.006)
        site.rgba = (1.0, 0.45, 0.0, 1.0)
        site.group = 4
    key = spec.add_key()
    key.name = "home"
    key.qpos = list(home)
    key.ctrl = list(home)
    return spec


_MIN_MASS = 1e-15
"""MuJoCo's ``mjMINVAL``: a moving body needs more mass than this [kg]."""


def _check_moving_masses(spec: mujoco.MjSpec, urdf: UrdfModel, modules: Mapping[str, str]) -> None:
    """Refuse a moving part without mass, naming the modules around it.

    MuJoCo fuses each moving body with the bodies fixed to it; the fused body must have
    mass. A bare joint module carries none, so two of them in a row (or one at the end of
    a massless chain) leave a moving part that MuJoCo refuses with ``mjMINVAL``.
    """
    owner = {rec.name: rec.instance for rec in urdf.joints}

    def who(joint: Any) -> str:
        ident = owner.get(joint.name, joint.name)
        module = modules.get(ident)
        return f"{ident!r} ({module})" if module else repr(ident)

    for body in spec.bodies:
        if body.name == "world" or not body.joints:
            continue
        mass, stack = 0.0, [body]
        moving: list[Any] = []
        while stack:  # the body and everything fixed to it
            part = stack.pop()
            if not part.explicitinertial and part.geoms:
                mass = np.inf  # MuJoCo derives its mass from its geometry
            mass += float(part.mass)
            for child in part.bodies:
                (moving if child.joints else stack).append(child)
        if mass > _MIN_MASS:
            continue
        joint = body.joints[0]
        if moving:
            after = moving[0].joints[0]
            raise BuildError(
                f"modules {who(joint)} and {who(after)}: nothing with mass lies between "
                f"joints {joint.name!r} and {after.name!r} (bare joint modules carry no "
                "mass), and MuJoCo cannot simulate a moving part without mass; put a link "
                "module between them"
            )
        raise BuildError(
            f"module {who(joint)}: nothing with mass moves with joint {joint.name!r} (bare "
            "joint modules carry no mass), and MuJoCo cannot simulate a moving part "
            "without mass; put a link module after it"
        )


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile, re-raising MuJoCo's errors as :class:`BuildError`."""
    try:
        return spec.compile()
    except ValueError as e:
        raise BuildError(
            f"MuJoCo could not compile the model: {' '.join(str(e).split())}"
        ) from None


def to_xml(spec: mujoco.MjSpec, model: mujoco.MjModel) -> str:
    """The MJCF text of a compiled spec, with every number at full precision."""
    try:
        text = spec.to_xml()
    except ValueError as e:
        raise BuildError(f"MuJoCo could not write the model: {' '.join(str(e).split())}") from None
    return full_precision(text, model)


def full_precision(text: str, model: mujoco.MjModel) -> str:
    """Rewrite the poses, sizes, ranges and gains in MuJoCo-written XML from ``model``.

    Every body, joint, geom, site and actuator must be named (the builder names them).
    ``<frame>`` elements are dissolved: their children's poses are taken from the compiled
    model, which expresses them in the body frame (for mesh geoms, with the compiler's
    recentring of the mesh undone).
    """
    # MuJoCo's own output: nested as deep as the robot's links (lxml stops at 256)
    root = ET.fromstring(text.encode(), ET.XMLParser(remove_blank_text=True, huge_tree=True))
    _rewrite_meshes(root, model)
    world = root.find("worldbody")
    if world is not None:
        _rewrite_body(world, model, 0)
    actuators = root.find("actuator")
    if actuators is not None:
        for el in actuators:
            name = el.get("name")
            if not name:
                continue
            i = model.actuator(name).id
            if el.get("ctrlrange") is not None:
                el.set("ctrlrange", _fmt(model.actuator_ctrlrange[i]))
            if el.get("kp") is not None:
                el.set("kp", format_float(model.actuator_gainprm[i, 0]))
            if el.get("forcerange") is not None:
                el.set("forcerange", _fmt(model.actuator_forcerange[i]))
    return str(ET.tostring(root, encoding="unicode", pretty_print=True))


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(format_float(float(v)) for v in values)


_SIZE_COUNT = {
    mujoco.mjtGeom.mjGEOM_SPHERE: 1,
    mujoco.mjtGeom.mjGEOM_CAPSULE: 2,
    mujoco.mjtGeom.mjGEOM_CYLINDER: 2,
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: 3,
    mujoco.mjtGeom.mjGEOM_BOX: 3,
    mujoco.mjtGeom.mjGEOM_PLANE: 3,
}


def _rewrite_body(el: Any, model: mujoco.MjModel, body_id: int) -> None:
    _dissolve_frames(el)
    if body_id > 0:
        el.set("pos", _fmt(model.body_pos[body_id]))
        el.set("quat", _fmt(model.body_quat[body_id]))
        inertial = el.find("inertial")
        if inertial is not None:
            inertial.attrib.pop("fullinertia", None)
            inertial.set("pos", _fmt(model.body_ipos[body_id]))
            inertial.set("quat", _fmt(model.body_iquat[body_id]))
            inertial.set("mass", format_float(model.body_mass[body_id]))
            inertial.set("diaginertia", _fmt(model.body_inertia[body_id]))
    for child in el:
        name = child.get("name")
        if child.tag == "body" and name:
            _rewrite_body(child, model, model.body(name).id)
        elif child.tag == "joint" and name:
            j = model.joint(name).id
            child.set("pos", _fmt(model.jnt_pos[j]))
            child.set("axis", _fmt(model.jnt_axis[j]))
            if child.get("range") is not None:
                child.set("range", _fmt(model.jnt_range[j]))
            dof = model.jnt_dofadr[j]
            for attr, value in (
                ("damping", model.dof_damping[dof]),
                ("armature", model.dof_armature[dof]),
                ("frictionloss", model.dof_frictionloss[dof]),
            ):
                if child.get(attr) is not None:
                    child.set(attr, format_float(float(value)))
            if child.get("actuatorfrcrange") is not None:
                child.set("actuatorfrcrange", _fmt(model.jnt_actfrcrange[j]))
        elif child.tag == "geom" and name:
            g = model.geom(name).id
            gtype = model.geom_type[g]
            child.attrib.pop("fromto", None)
            if gtype == mujoco.mjtGeom.mjGEOM_MESH:
                pos, quat = _authored_mesh_pose(model, g)
                child.set("pos", _fmt(pos))
                child.set("quat", _fmt(quat))
                continue
            child.set("pos", _fmt(model.geom_pos[g]))
            child.set("quat", _fmt(model.geom_quat[g]))
            count = _SIZE_COUNT.get(gtype)
            if count:
                child.set("size", _fmt(model.geom_size[g][:count]))
        elif child.tag == "site" and name:
            s = model.site(name).id
            child.set("pos", _fmt(model.site_pos[s]))
            child.set("quat", _fmt(model.site_quat[s]))


def _authored_mesh_pose(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, np.ndarray]:
    """The pose to write for mesh geom ``g`` (in its body's frame) so that compiling it
    again gives the compiled pose: the compiler moves a mesh to its centroid and principal
    axes and composes the geom's pose with that offset (compiled = authored * offset)."""
    mesh = model.geom_dataid[g]
    offset_pos, offset_quat = model.mesh_pos[mesh], model.mesh_quat[mesh]
    inverse = np.zeros(4)
    mujoco.mju_negQuat(inverse, offset_quat)
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, model.geom_quat[g], inverse)
    shift = np.zeros(3)
    mujoco.mju_rotVecQuat(shift, offset_pos, quat)
    return model.geom_pos[g] - shift, quat


def _rewrite_meshes(root: Any, model: mujoco.MjModel) -> None:
    """Mesh assets' scales at full precision."""
    asset = root.find("asset")
    if asset is None:
        return
    for mesh in asset.iter("mesh"):
        name = mesh.get("name")
        if name and mesh.get("scale") is not None:
            mesh.set("scale", _fmt(model.mesh_scale[model.mesh(name).id]))


def _dissolve_frames(el: Any) -> None:
    """Move the children of ``<frame>`` elements up into ``el`` (poses are rewritten after)."""
    while True:
        frames = [c for c in el if c.tag == "frame"]
        if not frames:
            return
        for frame in frames:
            index = list(el).index(frame)
            el.remove(frame)
            for offset, child in enumerate(list(frame)):
                el.insert(index + offset, child)
