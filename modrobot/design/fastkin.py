"""The fast path: a candidate's kinematics and dynamics without xacro, URDF or MuJoCo.

:meth:`FastChain.of` composes the candidate's module records (:mod:`.records`: one
expansion per module and parameter set, or a fit over continuous parameters) the way
:func:`~modrobot.assembly.urdf.compose` joins fragments: each module's input link is fixed
to its parent's output connector link, fixed joints are folded into the placement of the
next movable joint, and links rigidly attached to a joint form one body (as Pinocchio's
URDF parser merges them). How the modules join (which frame each mounts on, which bodies
and joints follow) is worked out once per module sequence and structure of its segments
(a parameter may add or drop a shape: an adapter of radius 0 has no tube); a candidate's
numbers (its segments' placements, masses, first moments, packed once per segment) are
then joined in one compiled call (:mod:`._chain_kernel`), which also leaves the arrays
that differ between candidates of one sequence in one row (:meth:`FastChain.stack` stacks
rows). The result is held twice:

- as NumPy arrays, for the batched forward kinematics, Jacobians and gravity torques the
  evaluation runs on many configurations at once (:meth:`FastChain.forward`);
- as a Pinocchio model (:attr:`FastChain.pin_model`, built on first use with
  ``addJoint``/``appendBodyToJoint``/``addBodyFrame``), whose frames have the full build's
  names and poses to 1e-9 m (``tests/design/test_fastkin.py``).

Joints are ordered as in the full build (``q``: one value per actuated joint, in the
assembly's joint order); continuous joints are revolute joints without limits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DesignError, ParameterError, SpecError, Where, did_you_mean
from ..modules.catalog import Catalog
from . import _chain_kernel
from .candidate import Candidate, Part
from .records import Records
from .segment import Segment, moments_moved

if TYPE_CHECKING:
    import pinocchio as pin

    from ..assembly.instance import Instance

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity in the world [m/s^2] (Pinocchio's default)."""

_RECORDS = Records()
"""Exact records shared by callers that do not bring their own."""

_STATIC: dict[tuple[Any, ...], dict[str, Any]] = {}
"""What :meth:`FastChain._static` computed, per :attr:`FastChain.layout_key`."""

_SHAPES: dict[tuple[Any, ...], tuple[Any, ...]] = {}
"""What :meth:`FastChain._shape_layout` computed, per :attr:`FastChain.layout_key`."""

_STACKED: dict[tuple[int, ...], tuple[list[Any], np.ndarray]] = {}
"""The last chains :meth:`FastChain.stack` stacked (by their ids, kept alive with them):
one batch stacks the chains of a module sequence several times."""

_TOPOLOGY: dict[tuple[Any, ...], tuple[Instance, ...]] = {}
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
    key = (catalog.roots, *modules)
    hit = _TOPOLOGY.get(key)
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
            _STATIC.clear()
            _SHAPES.clear()
            _PLANS.clear()
        _TOPOLOGY[key] = hit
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


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0])
_EYE4 = np.eye(4)
_ZERO1 = np.zeros(1)
_ZERO3 = np.zeros((1, 3))


def _rows(q: Any, dof: int) -> np.ndarray:
    """``q`` as a batch of configurations (B, dof); a chain without joints has one
    empty configuration per row (``reshape(-1, 0)`` cannot tell how many)."""
    arr: np.ndarray = np.asarray(q, dtype=float)
    if dof > 0:
        return arr.reshape(-1, dof)
    return arr.reshape(int(np.prod(arr.shape[:-1])) if arr.ndim > 1 else 1, 0)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products along the last axis (``np.cross`` without its overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def _norm(pose: np.ndarray) -> float:
    t = pose[:3, 3]
    return math.sqrt(float(t[0]) ** 2 + float(t[1]) ** 2 + float(t[2]) ** 2)


@dataclass(frozen=True)
class _Plan:
    """How a module sequence's segments join (what depends on the modules only, computed
    once per sequence by :func:`_plan`): per module, its parent module (``-1``: the base)
    and the parent's frame it mounts on (index, and whether that frame is on the parent's
    input body), its input body; per joint (traversal order), its module, its index in the
    module, its parent body, whether it starts from its module's input frame, its travel
    (prismatic: the farthest limit; else 0); the tool frame's module and frame index."""

    parent: tuple[int, ...]
    mount_frame: tuple[int, ...]
    mount_on_input: tuple[bool, ...]
    body_in: tuple[int, ...]
    body_maps: tuple[tuple[int, ...], ...]
    joints: tuple[tuple[int, int, int, bool, float], ...]
    on_input: tuple[int, ...]  # joints starting from their module's input frame
    names: tuple[str, ...]
    prismatic: tuple[bool, ...]
    limits: Mapping[str, tuple[float, float, float]]
    tool: tuple[int, int]  # (module, frame index); (-1, -1): none
    arrays: tuple[np.ndarray, ...]  # for the kernel: offset .. travel (compose's order)


_PLANS: dict[tuple[Any, ...], _Plan] = {}
"""What :func:`_plan` computed, per :attr:`FastChain.layout_key`."""


def _plan(instances: Sequence[Instance], segs: Sequence[Segment]) -> _Plan:
    """The joining plan of ``instances`` (their segments' structure, ``segs``)."""
    limits: dict[str, tuple[float, float, float]] = {}
    where: dict[str, int] = {}
    parents, frames, on_input, body_in_all = [], [], [], []
    body_maps: list[tuple[int, ...]] = []
    joints: list[tuple[int, int, int, bool, float]] = []
    names: list[str] = []
    prismatic: list[bool] = []
    for m, (inst, seg) in enumerate(zip(instances, segs, strict=True)):
        p = inst.id + "_"
        for j in inst.joints:
            lo = -np.inf if j.limits.lower is None else j.limits.lower
            hi = np.inf if j.limits.upper is None else j.limits.upper
            limits[p + j.name] = (lo, hi, j.limits.effort)
        if inst.parent is None:
            pm, f, body_in, from_input = -1, -1, 0, False
        else:
            pm = where[inst.parent]
            p_inst, p_seg = instances[pm], segs[pm]
            conn = p_inst.module.connector(inst.connector or "")
            if conn is None:
                raise DesignError(f"{inst.id!r}: unresolved mount")
            f = p_seg.frame_names.index(conn.link)
            lb = p_seg.frame_body[f]
            body_in, from_input = body_maps[pm][lb], lb == 0
        body_map = [body_in]
        for k, jname in enumerate(seg.joint_names):
            lb = seg.joint_parent[k]
            lo, hi, _ = limits[p + jname]
            travel = max(abs(lo), abs(hi)) if seg.prismatic[k] else 0.0
            joints.append((m, k, body_map[lb], lb == 0, travel))
            names.append(p + jname)
            prismatic.append(seg.prismatic[k])
            body_map.append(len(joints))
        where[inst.id] = m
        parents.append(pm)
        frames.append(f)
        on_input.append(from_input)
        body_in_all.append(body_in)
        body_maps.append(tuple(body_map))
    tool = (-1, -1)
    ees = [inst.name(e) for inst in instances for e in inst.module.end_effectors]
    if ees:  # as FastChain.frame finds it: the first module whose prefix and link match
        for m, (inst, seg) in enumerate(zip(instances, segs, strict=True)):
            prefix = inst.id + "_"
            if ees[0].startswith(prefix) and ees[0][len(prefix) :] in seg.frame_names:
                tool = (m, seg.frame_names.index(ees[0][len(prefix) :]))
                break
    starts = np.cumsum([0] + [len(seg.joint_names) for seg in segs])
    sizes = [4 + 24 * len(seg.joint_names) + 16 * len(seg.frame_names) for seg in segs]
    arrays = (
        np.cumsum([0, *sizes[:-1]]).astype(np.int64),
        np.array(parents, dtype=np.int64),
        np.array(frames, dtype=np.int64),
        np.array(on_input, dtype=np.bool_),
        np.array(body_in_all, dtype=np.int64),
        starts.astype(np.int64),
        np.array([j[3] for j in joints], dtype=np.bool_),
        np.array([j[2] for j in joints], dtype=np.int64),
        np.array([j[4] for j in joints], dtype=float),
    )
    return _Plan(
        tuple(parents),
        tuple(frames),
        tuple(on_input),
        tuple(body_in_all),
        tuple(body_maps),
        tuple(joints),
        tuple(n for n, j in enumerate(joints) if j[3]),
        tuple(names),
        tuple(prismatic),
        limits,
        tool,
        arrays,
    )


_SEGMENTS: dict[int, tuple[Segment, np.ndarray, np.ndarray, int]] = {}
"""Per segment (by id, kept alive with it): its numbers as the composition reads them
(:func:`._chain_kernel.pack`), its shapes' bounding radii [m] and its structure's number
(:data:`_STRUCTURES`)."""

_STRUCTURES: dict[tuple[Any, ...], int] = {}
"""A number per segment structure (:meth:`~.segment.Segment.structure`: joints, frames,
shapes), for the keys of what is computed once per module sequence: one module's
parameters may change its structure (an adapter of radius 0 has no tube, no shape)."""


def _segment_terms(seg: Segment) -> tuple[Segment, np.ndarray, np.ndarray, int]:
    hit = _SEGMENTS.get(id(seg))
    if hit is None:
        d = seg.shape_dims
        kind = np.array(seg.shape_kind, dtype=object)
        radius = np.where(  # of the sphere about each shape's centre that holds it [m]
            kind == "box",
            0.5 * np.sqrt((d * d).sum(axis=1)),
            np.where(kind == "cylinder", np.hypot(d[:, 0], 0.5 * d[:, 1]), d[:, 0]),
        ).astype(float)
        structure = _STRUCTURES.setdefault(seg.structure(), len(_STRUCTURES))
        hit = (seg, _chain_kernel.pack(seg), radius, structure)
        if len(_SEGMENTS) >= 8192:
            _SEGMENTS.clear()
        _SEGMENTS[id(seg)] = hit
    return hit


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
        self._instances: Sequence[Instance] = ()
        self._body_maps: tuple[tuple[int, ...], ...] = ()
        self._segs: Sequence[Segment] = []
        self._place_in = np.zeros((0, 4, 4))  # each module's input frame in its input body
        self._static_key: tuple[Any, ...] | None = None
        # arrays in traversal (topological) order; joint k moves body k + 1, body 0 is fixed
        self._parent = np.zeros(0, dtype=int)  # parent body of each joint's body
        self._placement = np.zeros((0, 4, 4))  # joint frame in the parent body frame
        self._axis = np.zeros((0, 3))
        self._prismatic = np.zeros(0, dtype=bool)
        self._order = np.zeros(0, dtype=int)  # traversal index -> index in q
        self._body_mass = np.zeros(1)
        self._body_first = np.zeros((1, 3))  # m c in the body frame
        self._tool_body = 0
        self._tool_placement = np.eye(4)
        self._tool_path = np.zeros(0, dtype=bool)  # joints (q order) that move the tool
        self._on_path = np.zeros(0, dtype=bool)  # the same, traversal order
        self.prismatic_q = np.zeros(0, dtype=bool)  # prismatic joints, q order
        self._prismatic_f = np.zeros(0)
        self._any_prismatic = False
        self._revolute_f = np.zeros(0)
        self._rk0 = self._rk1 = self._rk2 = np.zeros((0, 3, 3))  # Rodrigues terms per joint
        self._row = np.zeros(20)  # the row arrays, one after the other (_chain_kernel.ROW)
        self._t = self._raxis = np.zeros((0, 3))
        self._subtree = np.zeros((0, 1))  # [k, b]: body b moves with joint k (traversal)
        self._first_on_path = -1  # the first joint on the tool path (traversal order)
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
        modules = candidate.modules
        instances = _topology(modules, catalog)
        parts = candidate.parts
        if len(parts) != len(instances):
            raise DesignError(f"candidate: {len(parts)} parts for {len(instances)} modules")
        chain = cls.__new__(cls)  # every attribute set below (__init__: the defaults)
        segs = [records.part(instances[i].module, parts[i], catalog, i) for i in range(len(parts))]
        structures = tuple(_segment_terms(seg)[3] for seg in segs)
        chain._static_key = key = (catalog.roots, modules, structures)
        plan = _PLANS.get(key)
        if plan is None:
            plan = _PLANS[key] = _plan(instances, segs)
        chain._compose(instances, segs, plan)
        chain.base = np.eye(4) if base is None else np.asarray(base, dtype=float)
        chain.modules = len(instances)
        return chain

    def _compose(self, instances: Sequence[Instance], segs: Sequence[Segment], plan: _Plan) -> None:
        """Join the modules' segments as ``plan`` says: each module's input frame placed
        on its parent's connector frame, the joints that start from it placed with it,
        body masses and first moments summed, bounds of the distances from the base
        origin carried along."""
        packed = np.concatenate([_segment_terms(seg)[1] for seg in segs])
        row, placement, place_in, reach_in, body_reach, joint_reach = _chain_kernel.compose(
            packed, *plan.arrays
        )
        views = _chain_kernel.row_views(row, len(plan.joints))
        self.__dict__.update(views)
        self._row = row
        self._instances = instances
        self._body_maps = plan.body_maps
        self._segs = segs
        self._place_in = place_in
        self._finish(instances, plan, placement)
        self.mass = float(self._body_mass.sum())
        tm, tf = plan.tool
        if tm < 0:
            self._tool_placement[...] = _EYE4
            self.reach_bound = 0.0
        else:
            seg = segs[tm]
            lb, local = seg.frame_body[tf], seg.frame_place[tf]
            self._tool_placement[...] = place_in[tm] @ local if lb == 0 else local
            if lb == 0:
                self.reach_bound = float(reach_in[tm]) + _norm(local)
            else:
                self.reach_bound = float(body_reach[plan.body_maps[tm][lb]]) + _norm(local)
        self._reach_after_first(joint_reach)

    def _finish(
        self,
        instances: Sequence[Instance],
        plan: _Plan,
        placement: np.ndarray,
    ) -> None:
        self._placement = placement
        key = self._static_key
        static = _STATIC.get(key) if key is not None else None
        if static is None:
            parent = [gb for _, _, gb, _, _ in plan.joints]
            static = self._static(
                instances, parent, list(plan.prismatic), list(plan.names), plan.limits
            )
            if key is not None:
                _STATIC[key] = static
        self.__dict__.update(static)

    def frame(self, name: str) -> tuple[int, np.ndarray]:
        """The body of link ``name`` and its placement in the body frame."""
        for inst, seg, body_map, place_in in self._placed:
            prefix = inst.id + "_"
            if not name.startswith(prefix) or name[len(prefix) :] not in seg.frame_names:
                continue
            f = seg.frame_names.index(name[len(prefix) :])
            lb = seg.frame_body[f]
            local = seg.frame_place[f]
            return body_map[lb], (place_in @ local if lb == 0 else local)
        return 0, np.eye(4)

    @cached_property
    def frames(self) -> dict[str, tuple[int, np.ndarray]]:
        """Every link's body and placement in the body frame, by full link name."""
        out = {}
        for inst, seg, _, _ in self._placed:
            for local in seg.frame_names:
                out[inst.name(local)] = self.frame(inst.name(local))
        return out

    @cached_property
    def shape_arrays(
        self,
    ) -> tuple[np.ndarray, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
        """Every collision shape as arrays: bodies (S,), kinds, sizes (S, 3) (padded),
        placements in the body frames (S, 4, 4), bounding radii (S,) and link names."""
        body, kinds, dims, place, radius, links = FastChain.shape_stack([self])
        return body, kinds, dims[0], place[0], radius[0], links

    @staticmethod
    def shape_stack(
        chains: Sequence[FastChain],
    ) -> tuple[np.ndarray, tuple[str, ...], np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
        """:attr:`shape_arrays` of chains of one module sequence (their shapes on the same
        bodies), stacked: bodies (S,), kinds, sizes (C, S, 3), placements (C, S, 4, 4),
        bounding radii (C, S), link names; each chain's the numbers of its own."""
        first = chains[0]
        static = _SHAPES.get(first._static_key) if first._static_key is not None else None
        if static is None:
            static = first._shape_layout()
            if first._static_key is not None:
                _SHAPES[first._static_key] = static
        bodies, kinds, links, shaped, rows, mods = static
        c, s = len(chains), len(kinds)
        if not kinds:
            return bodies, (), np.zeros((c, 0, 3)), np.zeros((c, 0, 4, 4)), np.zeros((c, 0)), ()
        segs = [chain._segs[m] for chain in chains for m in shaped]
        dims = np.concatenate([seg.shape_dims for seg in segs]).reshape(c, s, 3)
        places = np.concatenate([seg.shape_place for seg in segs]).reshape(c, s, 4, 4)
        radius = np.concatenate([_segment_terms(seg)[2] for seg in segs]).reshape(c, s)
        if len(rows):  # the shapes on each module's input body, placed by its mount
            place_in = np.stack([chain._place_in for chain in chains])
            places[:, rows] = place_in[:, mods] @ places[:, rows]
        return bodies, kinds, dims, places, radius, links

    def _shape_layout(self) -> tuple[Any, ...]:
        """Where the shapes are, by module sequence: bodies, kinds, links, the modules
        with shapes, the shapes on each module's input body (placed by the module's
        mount) and their modules."""
        bodies: list[int] = []
        kinds: list[str] = []
        links: list[str] = []
        rows: list[int] = []
        mods: list[int] = []
        for m, (inst, seg, body_map, _) in enumerate(self._placed):
            local = list(seg.shape_body)
            rows += [len(bodies) + i for i, b in enumerate(local) if b == 0]
            mods += [m for b in local if b == 0]
            bodies += [body_map[b] for b in local]
            kinds += seg.shape_kind
            links += [inst.name(n) for n in seg.shape_link]
        shaped = tuple(m for m, placed in enumerate(self._placed) if placed[1].shape_kind)
        return (
            np.array(bodies, dtype=int),
            tuple(kinds),
            tuple(links),
            shaped,
            np.array(rows, dtype=int),
            np.array(mods, dtype=int),
        )

    @property
    def shapes(self) -> tuple[BodyShape, ...]:
        """Every collision shape, placed on its body."""
        body, kinds, dims, place, radius, links = self.shape_arrays
        n = {"box": 3, "cylinder": 2}
        return tuple(
            BodyShape(
                int(body[i]),
                kinds[i],
                tuple(float(v) for v in dims[i][: n.get(kinds[i], 1)]),
                place[i],
                float(radius[i]),
                links[i],
            )
            for i in range(len(kinds))
        )

    def _static(
        self,
        instances: Sequence[Instance],
        parent: list[int],
        prismatic: list[bool],
        names: list[str],
        limits: Mapping[str, tuple[float, float, float]],
    ) -> dict[str, Any]:
        """What depends on the module sequence only: joint order, limits, the tool's body
        and path, subtrees (computed once per sequence)."""
        q_names = tuple(inst.name(j.name) for inst in instances for j in inst.joints)
        index = {n: i for i, n in enumerate(q_names)}
        out: dict[str, Any] = {"dof": len(q_names), "joint_names": q_names}
        out["_parent"] = par = np.array(parent, dtype=int)
        out["_prismatic"] = pris = np.array(prismatic, dtype=bool)
        out["_order"] = order = np.array([index[n] for n in names], dtype=int)
        prismatic_q = np.zeros(len(q_names), dtype=bool)
        prismatic_q[order] = pris
        out["prismatic_q"] = prismatic_q
        out["limits"] = np.array([limits[n][:2] for n in q_names], dtype=float).reshape(-1, 2)
        out["effort"] = np.array([limits[n][2] for n in q_names], dtype=float)
        ees = [inst.name(e) for inst in instances for e in inst.module.end_effectors]
        out["tool_frame"] = tool = ees[0] if ees else ""
        out["_tool_body"] = tool_body = self.frame(tool)[0]
        n = len(parent)
        sub = np.zeros((n, n + 1))
        for k in range(n):
            sub[k, k + 1] = 1.0
        for k in range(n - 1, -1, -1):  # children come after parents
            b = par[k]
            if b > 0:
                sub[b - 1] = np.maximum(sub[b - 1], sub[k])
        out["_subtree"] = sub
        path = np.zeros(len(q_names), dtype=bool)
        on_path = np.zeros(n, dtype=bool)
        b = tool_body
        while b > 0:
            on_path[b - 1] = True
            path[order[b - 1]] = True
            b = par[b - 1]
        out["_tool_path"] = path
        out["_on_path"] = on_path
        out["_first_on_path"] = int(np.argmax(on_path)) if on_path.any() else -1
        out["_prismatic_f"] = pris.astype(float)
        out["_any_prismatic"] = bool(pris.any())
        out["_revolute_f"] = 1.0 - pris.astype(float)
        return out

    def _reach_after_first(self, joint_reach: np.ndarray) -> None:
        """The first joint on the tool's path, when it is fixed to the base (its origin
        never moves), and a bound of the tool's distance from that origin."""
        k = self._first_on_path
        if k < 0:
            self.first_joint = self._tool_placement[:3, 3].copy()
            self.reach_after_first = 0.0
        elif self._parent[k] == 0:
            self.first_joint = self._placement[k, :3, 3].copy()
            self.reach_after_first = max(self.reach_bound - float(joint_reach[k]), 0.0)
        else:
            self.first_joint = np.zeros(3)
            self.reach_after_first = self.reach_bound

    @cached_property
    def _placed(self) -> list[tuple[Instance, Segment, list[int], np.ndarray]]:
        """Each module's instance, segment, bodies (its segment's body ``b`` is body
        ``bodies[b]``) and input frame in its input body."""
        return [
            (inst, seg, list(bm), at)
            for inst, seg, bm, at in zip(
                self._instances, self._segs, self._body_maps, self._place_in, strict=True
            )
        ]

    _ROW_ARRAYS = (
        "_rk0",
        "_rk1",
        "_rk2",
        "_t",
        "_raxis",
        "_axis",
        "_tool_placement",
        "_body_first",
        "_body_mass",
    )
    """What differs between chains of one topology (one module sequence)."""

    @property
    def layout_key(self) -> tuple[Any, ...] | None:
        """The module sequence (with the catalog's roots) and its segments' structures:
        chains of one key have their shapes on the same bodies
        (:class:`~modrobot.design.constraints.Collider.group`)."""
        return self._static_key

    def topology(self) -> tuple[Any, ...]:
        """What :meth:`stack` needs equal: bodies, joints, their types and limits (one
        batch's IK projects and seeds every row by its first chain's), the tool."""
        return (
            tuple(self._parent),
            tuple(self._order),
            tuple(self._prismatic),
            self._tool_body,
            self.joint_names,
            self.limits.tobytes(),
        )

    @classmethod
    def stack(cls, chains: Sequence[FastChain], index: np.ndarray) -> FastChain:
        """One model whose row ``r`` of a batch is chain ``index[r]`` (chains of one
        topology): for :meth:`forward`, :meth:`tool`, :meth:`jacobian` and
        :meth:`gravity` on batches that mix candidates. Nothing else of it is valid."""
        first = chains[0]
        if len(chains) == 1:
            return first
        key = tuple(map(id, chains))
        hit = _STACKED.get(key)
        if hit is None:  # the chains' rows stacked once (kept with the chains themselves)
            hit = _STACKED[key] = (list(chains), np.stack([c._row for c in chains]))
            if len(_STACKED) > 16:
                del _STACKED[next(iter(_STACKED))]
        out = object.__new__(cls)
        out.__dict__.update(first.__dict__)
        out.__dict__.pop("pin_model", None)
        out._row = row = hit[1][index]
        out.__dict__.update(_chain_kernel.row_views(row, len(first._parent)))
        out.__dict__["_stacked"] = True
        return out

    def rows(self, index: np.ndarray) -> FastChain:
        """This model for the rows ``index`` of its batches (itself when not stacked)."""
        if not self.__dict__.get("_stacked"):
            return self
        out = object.__new__(type(self))
        out.__dict__.update(self.__dict__)
        out._row = row = self._row[index]
        out.__dict__.update(_chain_kernel.row_views(row, len(self._parent)))
        return out

    # ----------------------------------------------------------------- kinematics
    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body poses for a batch of configurations, in the base frame.

        Args:
            q: Shape (B, dof), in the order of :attr:`joint_names`.

        Returns:
            Rotations (B, n + 1, 3, 3) and positions (B, n + 1, 3) of every body (body 0:
            the base; body k + 1: the one joint k moves, in traversal order), views of one
            array of homogeneous transforms.
        """
        q = _rows(q, self.dof)
        batch = q.shape[0]
        n = len(self._parent)
        qt = q[:, self._order]  # (B, n), traversal order
        # every joint's transform in its parent body at once: placement times motion
        local = np.empty((batch, n, 4, 4))
        local[:, :, 3] = _LAST_ROW
        sin, cos1 = np.sin(qt)[:, :, None, None], (1.0 - np.cos(qt))[:, :, None, None]
        if self._any_prismatic:
            rmask = self._revolute_f[None, :, None, None]
            local[:, :, :3, :3] = self._rk0 + rmask * (sin * self._rk1 + cos1 * self._rk2)
            local[:, :, :3, 3] = self._t + (qt * self._prismatic_f)[:, :, None] * self._raxis
        else:
            local[:, :, :3, :3] = self._rk0 + sin * self._rk1 + cos1 * self._rk2
            local[:, :, :3, 3] = self._t
        out = np.empty((batch, n + 1, 4, 4))
        out[:, 0] = _EYE4
        parent = self._parent
        for k in range(n):
            if parent[k] == 0:  # on the base: the identity times the joint's transform
                out[:, k + 1] = local[:, k]
            else:
                np.matmul(out[:, parent[k]], local[:, k], out=out[:, k + 1])
        return out[:, :, :3, :3], out[:, :, :3, 3]

    def tool(self, rot: np.ndarray, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool frame's rotation (B, 3, 3) and position (B, 3) from body poses."""
        b, place = self._tool_body, self._tool_placement
        r = rot[:, b]
        return r @ place[..., :3, :3], pos[:, b] + (r @ place[..., :3, 3:])[..., 0]

    def jacobian(
        self, rot: np.ndarray, pos: np.ndarray, tool_pos: np.ndarray, *, linear: bool = False
    ) -> np.ndarray:
        """The tool frame's geometric Jacobian (B, 6, dof) in the base frame: linear rows
        first (velocity of the frame origin), then angular (as Pinocchio's
        ``LOCAL_WORLD_ALIGNED``); only the linear rows (B, 3, dof) with ``linear``."""
        batch = rot.shape[0]
        w = (rot[:, 1:] @ self._axis[..., None])[..., 0]  # (B, n, 3) joint axes
        d = tool_pos[:, None, :] - pos[:, 1:]
        lin = _cross(w, d)
        pris = self._prismatic
        if pris.any():
            lin[:, pris] = w[:, pris]
        jac = np.zeros((batch, 3 if linear else 6, self.dof))
        sel = self._on_path
        cols = self._order[sel]
        jac[:, :3, cols] = lin[:, sel].transpose(0, 2, 1)
        if not linear:
            ang = w * (~pris)[None, :, None]
            jac[:, 3:, cols] = ang[:, sel].transpose(0, 2, 1)
        return jac

    def gravity(self, rot: np.ndarray, pos: np.ndarray, gravity: np.ndarray) -> np.ndarray:
        """Generalized gravity (B, dof) (Pinocchio's ``computeGeneralizedGravity``): the
        joint torques [N m] or forces [N] that hold the bodies still.

        Args:
            gravity: Gravity in the base frame [m/s^2].
        """
        batch = rot.shape[0]
        first = (rot @ self._body_first[..., None])[..., 0] + pos * self._body_mass[..., None]
        sub_first = self._subtree @ first  # (B, n, 3): sum of m c over each joint's subtree
        sub_mass = self._body_mass @ self._subtree.T  # (n,) or (B, n)
        w = (rot[:, 1:] @ self._axis[..., None])[..., 0]
        arm = sub_first - sub_mass[..., None] * pos[:, 1:]
        torque = -np.einsum("bki,bki->bk", w, _cross(arm, gravity[None, None, :]))
        pris = self._prismatic
        if pris.any():
            torque[:, pris] = -(w[:, pris] @ gravity) * sub_mass[..., pris]
        out = np.zeros((batch, self.dof))
        out[:, self._order] = torque
        return out

    def fk(self, q: Any) -> np.ndarray:
        """The tool frame's pose in the world (base pose applied), 4x4."""
        rot, pos = self.forward(_rows(q, self.dof))
        r, p = self.tool(rot, pos)
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = r[0], p[0]
        return self.base @ out

    def frame_poses(self, q: Any) -> dict[str, np.ndarray]:
        """Every link frame's pose in the base frame (the full build's world), 4x4."""
        rot, pos = self.forward(_rows(q, self.dof))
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
    def _body_second(self) -> np.ndarray:
        """Second moment of mass of each body about its origin [kg m^2] (for Pinocchio)."""
        out = np.zeros((len(self._parent) + 1, 3, 3))
        for _, seg, body_map, place_in in self._placed:
            _, moved = moments_moved(float(seg.mass[0]), seg.first[0], seg.second[0], place_in)
            out[body_map[0]] += moved
            for k in range(len(seg.joint_names)):
                out[body_map[k + 1]] += seg.second[k + 1]
        return out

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


def reach_bound(
    parts: Sequence[Part],
    catalog: Catalog | None = None,
    records: Records | None = None,
    *,
    limits: bool = True,
) -> float:
    """An upper bound of the distance from the base origin to the tool frame [m].

    For partial chains too: the sum, module by module, of a bound of the distance from the
    input frame to the (first) output connector's frame (to the first end effector for a
    tool): the lengths of the steps between the joint origins on the way, whatever the
    joint values, prismatic joints at their longest travel. A goal farther than this from
    the base origin is out of reach of the chain and of anything that continues it, unless
    what the rest adds can bridge the difference.

    ``records``: where module segments come from (an :class:`~.evaluate.Evaluator`'s
    ``records`` fit the task's continuous parameters; default: exact expansions, cached).
    ``limits``: whether the joints keep within their limits (a task's ``joint_limits``):
    without, a prismatic joint on the way slides as far as it likes (the bound is
    ``inf``), as it does without position limits.
    """
    catalog = catalog or Catalog.default()
    records = records or _RECORDS
    total = 0.0
    for i, part in enumerate(parts):
        module = catalog.get(part.module)
        total += module_reach(module, records.part(module, part, catalog, i), limits=limits)
    return total


def module_reach(module: Any, seg: Segment, *, limits: bool = True) -> float:
    """Bound of the distance from a module's input frame to its first output connector's
    frame, or to its first end effector for a tool [m] (``limits``: as
    :func:`reach_bound`'s)."""
    if module.kind == "tool" and module.end_effectors:
        target = module.end_effectors[0]
    else:
        target = module.outputs[0].link if module.outputs else seg.frame_names[0]
    declared = {j.name: j.limits for j in module.joints}
    reach = [0.0]
    for k, name in enumerate(seg.joint_names):
        lb = seg.joint_parent[k]
        step = _norm(seg.placement[k])
        lim = declared.get(name)
        travel = 0.0
        if seg.prismatic[k] and lim is not None:
            if not limits or lim.lower is None or lim.upper is None:
                travel = math.inf
            else:
                travel = max(abs(lim.lower), abs(lim.upper))
        reach.append(reach[lb] + step + travel)
    if target not in seg.frame_names:
        return 0.0
    f = seg.frame_names.index(target)
    return reach[seg.frame_body[f]] + _norm(seg.frame_place[f])
