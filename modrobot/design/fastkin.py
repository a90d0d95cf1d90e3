"""The fast path: a candidate's kinematics and dynamics without xacro, URDF or MuJoCo.

:meth:`FastChain.of` composes the candidate's module records (:mod:`.records`: one
expansion per module and parameter set, or a fit over continuous parameters) the way
:func:`~modrobot.assembly.urdf.compose` joins fragments: each module's input link is fixed
to its parent's output connector link, fixed joints are folded into the placement of the
next movable joint, and links rigidly attached to a joint form one body (as Pinocchio's
URDF parser merges them). The result is held twice:

- as NumPy arrays, for the batched forward kinematics, Jacobians and gravity torques the
  evaluation runs on many configurations at once (:meth:`FastChain.forward`);
- as a Pinocchio model (:attr:`FastChain.pin_model`, built on first use with
  ``addJoint``/``appendBodyToJoint``/``addBodyFrame``), whose frames have the full build's
  names and poses to 1e-9 m (``tests/design/test_fastkin.py``).

Joints are ordered as in the full build (``q``: one value per actuated joint, in the
assembly's joint order); continuous joints are revolute joints without limits.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DesignError, ParameterError, SpecError, Where, did_you_mean
from ..modules.catalog import Catalog
from .candidate import Candidate, Part
from .records import ModuleRecord, Records, Shape

if TYPE_CHECKING:
    import pinocchio as pin

    from ..assembly.instance import Instance

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity in the world [m/s^2] (Pinocchio's default)."""

_RECORDS = Records()
"""Exact records shared by callers that do not bring their own."""

_TOPOLOGY: dict[tuple[str, ...], tuple[Instance, ...]] = {}
"""Resolved instances (ids, mounts, joints) per module sequence: connectors and ids depend
on the modules only, never on parameter values."""


@dataclass(frozen=True)
class BodyShape:
    """A collision shape on a body: its kind, sizes [m], placement in the body (joint)
    frame (4x4) and the radius of a sphere about its centre that holds it [m]."""

    body: int
    kind: str
    dims: tuple[float, ...]
    placement: np.ndarray
    radius: float
    link: str


def _topology(modules: tuple[str, ...], catalog: Catalog) -> tuple[Instance, ...]:
    key = (id(catalog), *modules)
    hit = _TOPOLOGY.get(key)  # type: ignore[arg-type]
    if hit is None:
        from ..assembly.resolve import resolve
        from ..spec import ModuleItem

        items = [
            ModuleItem(module=m, where=Where(key=f"parts[{i}]")) for i, m in enumerate(modules)
        ]
        try:
            hit = resolve(items, catalog)
        except SpecError as e:
            raise DesignError(f"candidate {' -> '.join(modules)}: {e}") from None
        except Exception as e:  # AssemblyError, ConnectorError: both ModrobotErrors
            raise DesignError(f"candidate {' -> '.join(modules)}: {e}") from None
        if len(_TOPOLOGY) > 10_000:
            _TOPOLOGY.clear()
        _TOPOLOGY[key] = hit  # type: ignore[index]
    return hit


def part_values(part: Part, catalog: Catalog, index: int = 0) -> dict[str, Any]:
    """Every parameter value of ``part``, validated (defaults for those it does not set).

    Raises:
        ParameterError: An unknown parameter or a bad value.
    """
    module = catalog.get(part.module)
    values = module.defaults()
    for key, raw in part.params:
        decl = module.parameter(key)
        where = Where(key=f"parts[{index}].{key}")
        if decl is None:
            names = [p.name for p in module.parameters]
            raise ParameterError(
                where,
                f"module {module.name!r} has no parameter {key!r}{did_you_mean(key, names)}",
            )
        values[key] = decl.coerce(raw, where)
    return values


def _shape_radius(s: Shape) -> float:
    if s.kind == "box":
        return 0.5 * float(np.linalg.norm(s.dims))
    if s.kind == "cylinder":
        return float(np.hypot(s.dims[0], 0.5 * s.dims[1]))
    return float(s.dims[0])


class FastChain:
    """The kinematic and dynamic model of a candidate, built from module records.

    Attributes:
        dof: Number of actuated joints.
        joint_names: Their names, as in the full build (the order of ``q``).
        limits: Position limits, shape (dof, 2) (``-inf``/``inf`` for continuous joints).
        effort: Effort limits [N m or N], shape (dof,).
        mass: Total mass [kg].
        reach_bound: Upper bound of the distance from the base origin to the tool frame [m].
        base: Pose of the base in the world, 4x4.
        tool_frame: Name of the tool frame (the first end effector).
        frames: Every link's name with its body and its placement in the body frame.
        shapes: Collision shapes, by body.
    """

    def __init__(self) -> None:  # built by :meth:`of`
        self.dof = 0
        self.joint_names: tuple[str, ...] = ()
        self.limits = np.zeros((0, 2))
        self.effort = np.zeros(0)
        self.mass = 0.0
        self.reach_bound = 0.0
        self.base = np.eye(4)
        self.tool_frame = ""
        self.frames: dict[str, tuple[int, np.ndarray]] = {}
        self.shapes: tuple[BodyShape, ...] = ()
        # arrays in traversal (topological) order; joint k moves body k + 1, body 0 is fixed
        self._parent = np.zeros(0, dtype=int)  # parent body of each joint's body
        self._placement = np.zeros((0, 4, 4))  # joint frame in the parent body frame
        self._axis = np.zeros((0, 3))
        self._prismatic = np.zeros(0, dtype=bool)
        self._order = np.zeros(0, dtype=int)  # traversal index -> index in q
        self._body_mass = np.zeros(1)
        self._body_first = np.zeros((1, 3))  # m c in the body frame
        self._body_second = np.zeros((1, 3, 3))  # about the body origin
        self._tool_body = 0
        self._tool_placement = np.eye(4)
        self._tool_path = np.zeros(0, dtype=bool)  # joints (q order) that move the tool
        self._subtree = np.zeros((0, 1))  # [k, b]: body b moves with joint k (traversal)
        self.first_joint = np.zeros(3)  # first movable joint on the tool path, base frame
        self.reach_after_first = 0.0  # bound of |tool - first joint| [m]
        self.modules = 0

    # ----------------------------------------------------------------- building
    @classmethod
    def of(
        cls,
        candidate: Candidate,
        catalog: Catalog | None = None,
        *,
        base: np.ndarray | None = None,
        records: Records | None = None,
    ) -> FastChain:
        """The fast model of ``candidate``.

        Args:
            candidate: The chain of parts, base first.
            catalog: Where the modules are found (default: the default catalog).
            base: Pose of the base in the world (default: identity).
            records: Where module records come from (fits for a task's ranges); default:
                exact expansions, cached per process.

        Raises:
            DesignError: The parts do not form a valid chain.
            ParameterError: A parameter is unknown or its value invalid.
        """
        catalog = catalog or Catalog.default()
        records = records or _RECORDS
        instances = _topology(candidate.modules, catalog)
        recs = [
            records.get(inst.module, part_values(part, catalog, i))
            for i, (inst, part) in enumerate(zip(instances, candidate.parts, strict=True))
        ]
        chain = cls()
        chain._compose(instances, recs)
        chain.base = np.eye(4) if base is None else np.asarray(base, dtype=float)
        chain.modules = len(instances)
        return chain

    def _compose(self, instances: Sequence[Instance], recs: Sequence[ModuleRecord]) -> None:
        link_at: dict[str, tuple[int, np.ndarray]] = {}  # full link name -> (body, placement)
        parent: list[int] = []
        placement: list[np.ndarray] = []
        axis: list[np.ndarray] = []
        prismatic: list[bool] = []
        names: list[str] = []
        limits: dict[str, tuple[float, float, float]] = {}
        masses = [0.0]
        firsts = [np.zeros(3)]
        seconds = [np.zeros((3, 3))]
        shapes: list[BodyShape] = []
        reach: dict[str, float] = {}  # bound of the distance from the base origin per link
        joint_reach: list[float] = []  # the same of each joint's origin
        for inst, rec in zip(instances, recs, strict=True):
            p = inst.id + "_"
            if inst.parent is None:
                link_at[p + rec.root] = (0, np.eye(4))
                reach[p + rec.root] = 0.0
            else:
                parent_inst = next(i for i in instances if i.id == inst.parent)
                conn = parent_inst.module.connector(inst.connector or "")
                if conn is None:
                    raise DesignError(f"{inst.id!r}: unresolved mount")
                link_at[p + rec.root] = link_at[parent_inst.name(conn.link)]
                reach[p + rec.root] = reach[parent_inst.name(conn.link)]
            for j in inst.joints:
                lo = -np.inf if j.limits.lower is None else j.limits.lower
                hi = np.inf if j.limits.upper is None else j.limits.upper
                limits[p + j.name] = (lo, hi, j.limits.effort)
            pending = list(rec.joints)
            while pending:  # parents before children, whatever the document order
                ready = [j for j in pending if p + j.parent in link_at]
                if not ready:
                    raise DesignError(f"module {inst.module.name!r}: links do not form a tree")
                for j in ready:
                    pending.remove(j)
                    body, place = link_at[p + j.parent]
                    pose = place @ j.origin
                    step = float(np.linalg.norm(j.origin[:3, 3]))
                    if j.type == "fixed":
                        link_at[p + j.child] = (body, pose)
                        reach[p + j.child] = reach[p + j.parent] + step
                        continue
                    parent.append(body)
                    placement.append(pose)
                    axis.append(j.axis)
                    prismatic.append(j.type == "prismatic")
                    names.append(p + j.name)
                    link_at[p + j.child] = (len(parent), np.eye(4))
                    lo, hi, _ = limits[p + j.name]
                    travel = max(abs(lo), abs(hi)) if j.type == "prismatic" else 0.0
                    reach[p + j.child] = reach[p + j.parent] + step + travel
                    joint_reach.append(reach[p + j.parent] + step)
                    masses.append(0.0)
                    firsts.append(np.zeros(3))
                    seconds.append(np.zeros((3, 3)))
            for lname, link in rec.links.items():
                body, place = link_at[p + lname]
                rot, t = place[:3, :3], place[:3, 3]
                m, h, second = link.mass, link.first, link.second
                # moments of the link moved into the body frame (parallel axis theorem
                # about the body origin: I_O' = R I_O R^T + m (|t|^2 + 2 t.Rc) - ... )
                rh = rot @ h
                masses[body] += m
                firsts[body] = firsts[body] + rh + m * t
                cross = np.outer(t, rh) + np.outer(rh, t)
                shift = m * (float(t @ t) * np.eye(3) - np.outer(t, t))
                shift += 2.0 * float(t @ rh) * np.eye(3) - cross
                seconds[body] = seconds[body] + rot @ second @ rot.T + shift
                for s in link.shapes:
                    shapes.append(
                        BodyShape(
                            body, s.kind, s.dims, place @ s.placement, _shape_radius(s), p + lname
                        )
                    )
        self._finish(instances, link_at, parent, placement, axis, prismatic, names, limits)
        self._body_mass = np.array(masses)
        self._body_first = np.array(firsts)
        self._body_second = np.array(seconds)
        self.mass = float(self._body_mass.sum())
        self.shapes = tuple(shapes)
        self.reach_bound = reach[self.tool_frame] if self.tool_frame in reach else 0.0
        self._reach_after_first(joint_reach)

    def _finish(
        self,
        instances: Sequence[Instance],
        link_at: dict[str, tuple[int, np.ndarray]],
        parent: list[int],
        placement: list[np.ndarray],
        axis: list[np.ndarray],
        prismatic: list[bool],
        names: list[str],
        limits: Mapping[str, tuple[float, float, float]],
    ) -> None:
        q_names = tuple(inst.name(j.name) for inst in instances for j in inst.joints)
        index = {n: i for i, n in enumerate(q_names)}
        self.dof = len(q_names)
        self.joint_names = q_names
        self._parent = np.array(parent, dtype=int)
        self._placement = np.array(placement).reshape(-1, 4, 4)
        self._axis = np.array(axis).reshape(-1, 3)
        self._prismatic = np.array(prismatic, dtype=bool)
        self._order = np.array([index[n] for n in names], dtype=int)
        self.limits = np.array([limits[n][:2] for n in q_names], dtype=float).reshape(-1, 2)
        self.effort = np.array([limits[n][2] for n in q_names], dtype=float)
        self.frames = dict(link_at)
        ees = [inst.name(e) for inst in instances for e in inst.module.end_effectors]
        self.tool_frame = ees[0] if ees else ""
        self._tool_body, self._tool_placement = link_at.get(self.tool_frame, (0, np.eye(4)))
        n = len(parent)
        sub = np.zeros((n, n + 1))
        for k in range(n):
            sub[k, k + 1] = 1.0
        for k in range(n - 1, -1, -1):  # children come after parents
            b = self._parent[k]
            if b > 0:
                sub[b - 1] = np.maximum(sub[b - 1], sub[k])
        self._subtree = sub
        path = np.zeros(self.dof, dtype=bool)
        on_path = np.zeros(n, dtype=bool)
        b = self._tool_body
        while b > 0:
            on_path[b - 1] = True
            path[self._order[b - 1]] = True
            b = self._parent[b - 1]
        self._tool_path = path
        self._on_path = on_path

    def _reach_after_first(self, joint_reach: Sequence[float]) -> None:
        """The first joint on the tool's path, when it is fixed to the base (its origin
        never moves), and a bound of the tool's distance from that origin."""
        first = [k for k in range(len(self._parent)) if self._on_path[k]]
        self.first_joint = np.zeros(3)
        self.reach_after_first = self.reach_bound
        if not first:
            self.first_joint = self._tool_placement[:3, 3].copy()
            self.reach_after_first = 0.0
        elif self._parent[first[0]] == 0:
            k = first[0]
            self.first_joint = self._placement[k][:3, 3].copy()
            self.reach_after_first = max(self.reach_bound - joint_reach[k], 0.0)

    # ----------------------------------------------------------------- kinematics
    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body poses for a batch of configurations, in the base frame.

        Args:
            q: Shape (B, dof), in the order of :attr:`joint_names`.

        Returns:
            Rotations (B, dof + 1, 3, 3) and positions (B, dof + 1, 3) of every body (body
            0: the base; body k + 1: the one joint k moves, in traversal order).
        """
        q = np.asarray(q, dtype=float).reshape(-1, self.dof)
        batch = q.shape[0]
        n = len(self._parent)
        rot = np.empty((batch, n + 1, 3, 3))
        pos = np.empty((batch, n + 1, 3))
        rot[:, 0] = np.eye(3)
        pos[:, 0] = 0.0
        for k in range(n):
            b = self._parent[k]
            place = self._placement[k]
            r_par, p_par = rot[:, b], pos[:, b]
            r_joint = r_par @ place[:3, :3]
            p_joint = p_par + r_par @ place[:3, 3]
            value = q[:, self._order[k]]
            a = self._axis[k]
            if self._prismatic[k]:
                rot[:, k + 1] = r_joint
                pos[:, k + 1] = p_joint + (r_joint @ a) * value[:, None]
            else:
                c, s = np.cos(value), np.sin(value)
                skew = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
                skew2 = skew @ skew
                local = np.eye(3) + s[:, None, None] * skew + (1.0 - c)[:, None, None] * skew2
                rot[:, k + 1] = r_joint @ local
                pos[:, k + 1] = p_joint
        return rot, pos

    def tool(self, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool frame's rotation (B, 3, 3) and position (B, 3) from body poses."""
        b, place = self._tool_body, self._tool_placement
        r = rot[:, b]
        return r @ place[:3, :3], pos[:, b] + r @ place[:3, 3]

    def jacobian(self, rot: np.ndarray, pos: np.ndarray, tool_pos: np.ndarray) -> np.ndarray:
        """The tool frame's geometric Jacobian (B, 6, dof) in the base frame: linear rows
        first (velocity of the frame origin), then angular (as Pinocchio's
        ``LOCAL_WORLD_ALIGNED``)."""
        batch = rot.shape[0]
        jac = np.zeros((batch, 6, self.dof))
        for k in np.nonzero(self._on_path)[0]:
            body = k + 1
            w = rot[:, body] @ self._axis[k]
            col = self._order[k]
            if self._prismatic[k]:
                jac[:, :3, col] = w
            else:
                jac[:, :3, col] = np.cross(w, tool_pos - pos[:, body])
                jac[:, 3:, col] = w
        return jac

    def gravity(self, rot: np.ndarray, pos: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """Generalized gravity (B, dof) (Pinocchio's ``computeGeneralizedGravity``): the
        joint torques [N m] or forces [N] that hold the bodies still.

        Args:
            gravity: Gravity in the base frame [m/s^2].
        """
        batch = rot.shape[0]
        first = np.einsum("bkij,kj->bki", rot, self._body_first) + pos * self._body_mass[:, None]
        sub_first = np.einsum("kb,nbi->nki", self._subtree, first)  # (B, n, 3): sum m c
        sub_mass = self._subtree @ self._body_mass  # (n,)
        out = np.zeros((batch, self.dof))
        for k in range(len(self._parent)):
            body = k + 1
            w = rot[:, body] @ self._axis[k]
            if self._prismatic[k]:
                force = sub_mass[k] * gravity
                out[:, self._order[k]] = -(w @ force)
            else:
                arm = sub_first[:, k] - sub_mass[k] * pos[:, body]
                out[:, self._order[k]] = -np.einsum("bi,bi->b", w, np.cross(arm, gravity))
        return out

    def fk(self, q: Any) -> np.ndarray:
        """The tool frame's pose in the world (base pose applied), 4x4."""
        rot, pos = self.forward(np.asarray(q, dtype=float).reshape(1, self.dof))
        r, p = self.tool(rot, pos)
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = r[0], p[0]
        return self.base @ out

    def frame_poses(self, q: Any) -> dict[str, np.ndarray]:
        """Every link frame's pose in the base frame (the full build's world), 4x4."""
        rot, pos = self.forward(np.asarray(q, dtype=float).reshape(1, self.dof))
        out = {}
        for name, (body, place) in self.frames.items():
            pose = np.eye(4)
            pose[:3, :3] = rot[0, body] @ place[:3, :3]
            pose[:3, 3] = pos[0, body] + rot[0, body] @ place[:3, 3]
            out[name] = pose
        return out

    @property
    def tool_path(self) -> np.ndarray:
        """Which joints (in ``q`` order) move the tool frame."""
        return self._tool_path

    @property
    def parents(self) -> np.ndarray:
        """Parent body of each body 1..n (0: the base)."""
        return np.concatenate([[-1], self._parent])

    # ----------------------------------------------------------------- Pinocchio
    @cached_property
    def pin_model(self) -> pin.Model:
        """The Pinocchio model (fixed base; world = the base link), built on first use.

        Its joints are in traversal order: :meth:`pin_q` maps ``q`` onto its
        configuration vector.
        """
        import pinocchio as pin

        model = pin.Model()
        model.name = "candidate"
        joint_ids = [0]
        for k in range(len(self._parent)):
            place = self._placement[k]
            se3 = pin.SE3(place[:3, :3].copy(), place[:3, 3].copy())
            a = self._axis[k].copy()
            if self._prismatic[k]:
                jmodel: Any = pin.JointModelPrismaticUnaligned(a)
            else:
                jmodel = pin.JointModelRevoluteUnaligned(a)
            col = self._order[k]
            lo, hi = self.limits[col]
            big = np.array([1e10])
            jid = model.addJoint(
                joint_ids[self._parent[k]],
                jmodel,
                se3,
                self.joint_names[col],
                np.array([self.effort[col]]),
                np.array([1e10]),
                np.array([lo]) if np.isfinite(lo) else -big,
                np.array([hi]) if np.isfinite(hi) else big,
            )
            joint_ids.append(jid)
        for body in range(len(self._parent) + 1):
            m = float(self._body_mass[body])
            if m <= 0.0:
                continue
            c = self._body_first[body] / m
            about_com = self._body_second[body] - m * (float(c @ c) * np.eye(3) - np.outer(c, c))
            inertia = pin.Inertia(m, c, about_com)
            model.appendBodyToJoint(joint_ids[body], inertia, pin.SE3.Identity())
        for name, (body, place) in self.frames.items():
            se3 = pin.SE3(place[:3, :3].copy(), place[:3, 3].copy())
            model.addFrame(pin.Frame(name, joint_ids[body], se3, pin.FrameType.BODY))
        return model

    def pin_q(self, q: Any) -> np.ndarray:
        """Pinocchio's configuration vector of :attr:`pin_model` for ``q``."""
        q = np.asarray(q, dtype=float).reshape(self.dof)
        return np.asarray(q[self._order])


def reach_bound(parts: Sequence[Part], catalog: Catalog | None = None) -> float:
    """An upper bound of the distance from the base origin to the tool frame [m].

    For partial chains too: the sum, module by module, of the distances between the input
    link and the output connector (the tool frame for a tool), each joint's step counted
    by its length whatever the joint values, prismatic joints at their longest travel. A
    goal farther than this from the base origin is out of reach of the chain, and of
    anything that continues it beyond the bound of what the rest could add.
    """
    catalog = catalog or Catalog.default()
    total = 0.0
    for i, part in enumerate(parts):
        module = catalog.get(part.module)
        rec = _RECORDS.get(module, part_values(part, catalog, i))
        total += module_reach(module, rec)
    return total


def module_reach(module: Any, rec: ModuleRecord) -> float:
    """Bound of the distance from a module's input link to its (first) output connector's
    link, or to its first end effector for a tool [m]."""
    target = module.end_effectors[0] if module.kind == "tool" and module.end_effectors else None
    if target is None:
        outs = module.outputs
        target = outs[0].link if outs else rec.root
    limits = {j.name: j.limits for j in module.joints}
    dist = {rec.root: 0.0}
    pending = list(rec.joints)
    while pending:
        ready = [j for j in pending if j.parent in dist]
        if not ready:
            break
        for j in ready:
            pending.remove(j)
            step = float(np.linalg.norm(j.origin[:3, 3]))
            if j.type == "prismatic" and j.name in limits:
                lim = limits[j.name]
                step += max(abs(lim.lower or 0.0), abs(lim.upper or 0.0))
            dist[j.child] = dist[j.parent] + step
    return dist.get(target, 0.0)
