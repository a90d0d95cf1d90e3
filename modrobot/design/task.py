"""Design tasks: what a robot must do and which modules it may be built from.

A task file (``examples/design/*.yaml``) is parsed once, at the edge, into a
:class:`DesignTask`::

    name: shelf_reach
    base: {position: [0, 0, 0], rpy: [0, 0, 0]}     # the robot's base in the world
    inventory:                                       # the modules owned, and how many
      - {module: fixed_base, params: {height: {range: [0.05, 0.3]}}}
      - {module: revolute, count: 4, params: {axis: {choice: [[0, 0, 1], [0, 1, 0]]}}}
      - {module: link, count: 2, params: {length: {range: [0.1, 0.5], step: 0.05}}}
      - tool_flange
    goals:                                           # in the world [m]; rpy: a pose
      - [0.4, 0.1, 0.3]
      - {position: [0.3, -0.2, 0.2], rpy: [3.1416, 0, 0], angle_tolerance: 0.05}
    ordered: false                                   # true: the goals are a path
    obstacles:
      - {shape: box, size: [0.4, 0.4, 0.02], position: [0.5, 0, 0.15]}
    constraints: {max_dof: 6, max_mass: 8, collisions: true, torque_margin: 1.5}
    objective: {mass: 1.0, modules: 0.1, manipulability: 0.5}

A parameter of an inventory item is a fixed value (as in a spec), ``{choice: [...]}`` (one
of the values) or ``{range: [lo, hi], step: s}`` (a number in ``[lo, hi]``; ``step``, if
given, the grid of an enumeration). Module and parameter names and every value are checked
against the catalog here; every error is a :class:`~modrobot.errors.DesignTaskError` that
names the file, the line, the key, what was expected and the nearest valid name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import check_mapping, kind_of
from .._yaml import line_of, load_yaml, read_source
from ..errors import DesignTaskError, ModrobotError, SpecError, Where, did_you_mean
from ..modules.catalog import Catalog
from ..modules.module_info import ModuleInfo
from ..modules.parameters import Parameter

TOP_KEYS = (
    "name",
    "description",
    "base",
    "inventory",
    "goals",
    "ordered",
    "obstacles",
    "constraints",
    "objective",
)
"""Keys of a task file's top-level mapping."""

ITEM_KEYS = ("module", "count", "params")
POSE_KEYS = ("position", "rpy")
GOAL_KEYS = ("position", "rpy", "tolerance", "angle_tolerance")
OBSTACLE_KEYS = ("shape", "size", "position", "rpy")
SHAPES = {"box": 3, "sphere": 1, "cylinder": 2}
"""Obstacle shapes and the length of their ``size``: box full extents (x, y, z); sphere
(radius,); cylinder (radius, length along its z axis) [m]."""
CONSTRAINT_KEYS = (
    "max_dof",
    "min_dof",
    "max_mass",
    "max_modules",
    "collisions",
    "torque_margin",
    "joint_limits",
)
OBJECTIVE_KEYS = ("mass", "modules", "torque", "manipulability", "dof")
PARAM_FORMS = ("choice", "range", "step")

DEFAULT_TOLERANCE = 1e-3
"""Position tolerance of a goal unless it gives one [m]."""
DEFAULT_ANGLE_TOLERANCE = 0.02
"""Orientation tolerance of a goal with ``rpy`` unless it gives one [rad]."""
MAX_COUNT = 100
"""Most modules of one kind an inventory may hold."""
MAX_ITEMS = 1000
"""Most goals, obstacles or inventory items a task may list."""
MAX_NAME = 200
"""Longest task name [characters]."""
MAX_COORDINATE = 1e4
"""Largest coordinate of a goal, base or obstacle [m]."""


# ----------------------------------------------------------------------------- values
@dataclass(frozen=True)
class Choice:
    """A discrete parameter choice: one of ``values`` (each valid for the parameter)."""

    values: tuple[Any, ...]


@dataclass(frozen=True)
class Range:
    """A continuous parameter: a number in ``[lo, hi]``.

    Attributes:
        lo: Lowest value.
        hi: Highest value.
        step: Grid of an enumeration (``lo, lo + step, ..., hi``), or ``None``.
    """

    lo: float
    hi: float
    step: float | None = None


ParamSpec = Any
"""A fixed value (as a spec writes it, validated), a :class:`Choice` or a :class:`Range`."""


@dataclass(frozen=True)
class InventoryItem:
    """Modules of one kind the designer owns.

    Attributes:
        module: Catalog module name.
        count: How many are owned (>= 1).
        params: Per parameter set by the task: a fixed value, a :class:`Choice` or a
            :class:`Range` (the others keep the module's defaults).
        role: ``base``, ``joint``, ``link`` or ``tool`` (the module's kind).
    """

    module: str
    count: int
    params: Mapping[str, ParamSpec]
    role: str


@dataclass(frozen=True, eq=False)
class Goal:
    """A place the tool must reach.

    Attributes:
        position: Target of the tool frame's origin, in the world [m].
        rotation: Target orientation of the tool frame in the world (3x3), or ``None``.
        tolerance: Largest position error accepted [m].
        angle_tolerance: Largest orientation error accepted, when ``rotation`` is set [rad].
    """

    position: tuple[float, float, float]
    rotation: np.ndarray | None
    tolerance: float = DEFAULT_TOLERANCE
    angle_tolerance: float = DEFAULT_ANGLE_TOLERANCE


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A solid the robot must not touch.

    Attributes:
        shape: ``box``, ``sphere`` or ``cylinder``.
        size: Box: full extents (x, y, z); sphere: (radius,); cylinder: (radius, length
            along its z axis) [m].
        pose: Pose of its centre in the world, 4x4.
    """

    shape: str
    size: tuple[float, ...]
    pose: np.ndarray


@dataclass(frozen=True)
class Constraints:
    """What a design must satisfy to be feasible (``None``: no bound).

    Attributes:
        max_dof: Most actuated joints.
        min_dof: Fewest actuated joints.
        max_mass: Largest total mass [kg].
        max_modules: Most modules, base and tool included.
        collisions: No contact with the obstacles or between non-adjacent links, at every
            goal pose.
        torque_margin: Gravity torque at every goal pose at most ``effort / margin`` for
            every joint, or ``None`` for no torque check.
        joint_limits: Goal poses within the joint limits.
    """

    max_dof: int | None = None
    min_dof: int | None = None
    max_mass: float | None = None
    max_modules: int | None = None
    collisions: bool = True
    torque_margin: float | None = 1.0
    joint_limits: bool = True


@dataclass(frozen=True)
class Objective:
    """Weights of the objective, a weighted sum where lower is better.

    Attributes:
        mass: Per kg of total mass.
        modules: Per module.
        torque: Per unit of the largest gravity torque ratio ``|tau| / effort`` at the goals.
        manipulability: Subtracted, per unit of the smallest ``sqrt(det(J J^T))`` (position
            rows) at the goals.
        dof: Per actuated joint.
    """

    mass: float = 1.0
    modules: float = 0.0
    torque: float = 0.0
    manipulability: float = 0.0
    dof: float = 0.0


@dataclass(frozen=True, eq=False)
class DesignTask:
    """A parsed design task.

    Attributes:
        name: Task name.
        path: The file it was read from, if any.
        base: Pose of the robot's base in the world, 4x4.
        base_module: The base module, when the inventory holds exactly one kind of base.
        inventory: The modules owned.
        goals: The places the tool must reach, in the world.
        ordered: The goals are a path, visited in this order.
        obstacles: Solids in the world.
        constraints: What a design must satisfy.
        objective: What a design should minimise.
        description: Free text for people.
    """

    name: str
    path: Path | None
    base: np.ndarray
    base_module: str | None
    inventory: tuple[InventoryItem, ...]
    goals: tuple[Goal, ...]
    ordered: bool
    obstacles: tuple[Obstacle, ...]
    constraints: Constraints
    objective: Objective
    description: str = field(default="")

    def item(self, module: str) -> InventoryItem | None:
        """The inventory item of ``module``, or ``None``."""
        return next((i for i in self.inventory if i.module == module), None)


# ----------------------------------------------------------------------------- parsing
def task_schema(catalog: Catalog | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a task file for ``catalog``'s modules
    (``docs/design.schema.json`` is this schema for the built-in catalog)."""
    from .schema import design_schema

    return design_schema(catalog)


def load_task(path: str | Path, catalog: Catalog | None = None) -> DesignTask:
    """Read and parse a task file (at most 1 MB, read bounded).

    Raises:
        DesignTaskError: Unreadable, invalid YAML or a malformed task; the message gives
            the file, line and key.
    """
    try:
        data = load_yaml(read_source(path), str(path))
    except DesignTaskError:
        raise
    except SpecError as e:
        raise DesignTaskError(e.where, e.problem) from None
    return parse_task(data, str(path), catalog, path=Path(path))


def parse_task(
    data: Mapping[str, Any],
    where: str = "<task>",
    catalog: Catalog | None = None,
    *,
    path: Path | None = None,
) -> DesignTask:
    """Parse a task from plain data (as loaded from YAML or JSON).

    Raises:
        DesignTaskError: A malformed task; the message gives the place and the problem.
    """
    catalog = catalog or Catalog.default()
    top = Where(where, line_of(data, "inventory") if isinstance(data, dict) else None)
    if data is None:
        raise DesignTaskError(top, "the task is empty; expected a mapping with 'inventory'")
    check_mapping(
        data, top, allowed=TOP_KEYS, required=("inventory", "goals"), fail=_fail, what="key"
    )

    def at(key: str) -> Where:
        return top.at(key, line_of(data, key))

    name = data.get("name")
    if name is None:
        name = path.stem if path is not None else "design"
    if not isinstance(name, str) or not name:
        raise DesignTaskError(at("name"), f"expected text, got {kind_of(name)}")
    if len(name) > MAX_NAME or any(ord(c) < 32 for c in name):
        raise DesignTaskError(
            at("name"), f"expected one line of at most {MAX_NAME} characters, got {name[:40]!r}"
        )
    description = data.get("description", "")
    if not isinstance(description, str):
        raise DesignTaskError(at("description"), f"expected text, got {kind_of(description)}")
    base = _pose(data.get("base", {}), at("base"))
    inventory = _inventory(data["inventory"], at("inventory"), catalog)
    bases = [i.module for i in inventory if i.role == "base"]
    goals_raw = _list(data["goals"], at("goals"), "goals", nonempty=True)
    goals = tuple(
        _goal(g, at("goals").at(f"[{i}]", line_of(goals_raw, i))) for i, g in enumerate(goals_raw)
    )
    ordered = _bool(data, "ordered", top, False)
    obstacles_raw = _list(data.get("obstacles", []), at("obstacles"), "obstacles")
    obstacles = tuple(
        _obstacle(o, at("obstacles").at(f"[{i}]", line_of(obstacles_raw, i)))
        for i, o in enumerate(obstacles_raw)
    )
    constraints = _constraints(data.get("constraints", {}), at("constraints"))
    objective = _objective(data.get("objective", {}), at("objective"))
    return DesignTask(
        name=name,
        path=path,
        base=base,
        base_module=bases[0] if len(bases) == 1 else None,
        inventory=inventory,
        goals=goals,
        ordered=ordered,
        obstacles=obstacles,
        constraints=constraints,
        objective=objective,
        description=description.strip(),
    )


def _fail(where: Where, problem: str) -> ModrobotError:
    return DesignTaskError(where, problem)


def _list(value: Any, where: Where, what: str, *, nonempty: bool = False) -> list[Any]:
    if not isinstance(value, list):
        raise DesignTaskError(where, f"expected a list of {what}, got {kind_of(value)}")
    if nonempty and not value:
        raise DesignTaskError(where, f"expected at least one entry in {what}, got none")
    if len(value) > MAX_ITEMS:
        raise DesignTaskError(where, f"expected at most {MAX_ITEMS} {what}, got {len(value)}")
    return value


def _number(
    mapping: Mapping[str, Any],
    key: str,
    where: Where,
    *,
    default: float | None = None,
    low: float | None = None,
    positive: bool = False,
    required: bool = False,
) -> float | None:
    if key not in mapping or (mapping[key] is None and not required):
        if required:
            raise DesignTaskError(where, f"missing required key {key!r}")
        return default
    value = mapping[key]
    here = where.at(key, line_of(mapping, key))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignTaskError(here, f"expected a number, got {kind_of(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise DesignTaskError(here, f"expected a finite number, got {value}")
    if positive and value <= 0:
        raise DesignTaskError(here, f"expected a positive number, got {value:g}")
    if low is not None and value < low:
        raise DesignTaskError(here, f"expected a number >= {low:g}, got {value:g}")
    return value


def _int(mapping: Mapping[str, Any], key: str, where: Where, low: int) -> int | None:
    if key not in mapping or mapping[key] is None:
        return None
    value = mapping[key]
    here = where.at(key, line_of(mapping, key))
    if isinstance(value, bool) or not isinstance(value, int):
        raise DesignTaskError(here, f"expected an integer >= {low}, got {kind_of(value)}")
    if value < low:
        raise DesignTaskError(here, f"expected an integer >= {low}, got {value}")
    return value


def _bool(mapping: Mapping[str, Any], key: str, where: Where, default: bool) -> bool:
    if key not in mapping:
        return default
    value = mapping[key]
    if not isinstance(value, bool):
        here = where.at(key, line_of(mapping, key))
        raise DesignTaskError(here, f"expected true or false, got {kind_of(value)}")
    return value


def _vector(value: Any, where: Where, size: int, *, bound: float = MAX_COORDINATE) -> np.ndarray:
    expected = f"expected a list of {size} numbers"
    if not isinstance(value, list):
        raise DesignTaskError(where, f"{expected}, got {kind_of(value)}")
    if len(value) != size:
        raise DesignTaskError(where, f"{expected}, got {len(value)}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise DesignTaskError(where, f"{expected}, got {kind_of(v)} in the list")
    out = np.array(value, dtype=float)
    if not np.all(np.isfinite(out)) or np.any(np.abs(out) > bound):
        raise DesignTaskError(
            where, f"expected finite numbers within +-{bound:g}, got {out.tolist()}"
        )
    return out


def rpy_matrix(rpy: Any) -> np.ndarray:
    """The rotation of URDF roll, pitch, yaw: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _pose(value: Any, where: Where, keys: tuple[str, ...] = POSE_KEYS) -> np.ndarray:
    check_mapping(value, where, allowed=keys, fail=_fail)
    pose = np.eye(4)
    if "position" in value:
        pose[:3, 3] = _vector(
            value["position"], where.at("position", line_of(value, "position")), 3
        )
    if "rpy" in value:
        rpy = _vector(value["rpy"], where.at("rpy", line_of(value, "rpy")), 3, bound=100.0)
        pose[:3, :3] = rpy_matrix(rpy)
    return pose


def _goal(value: Any, where: Where) -> Goal:
    if isinstance(value, list):
        value = {"position": value}
    check_mapping(value, where, allowed=GOAL_KEYS, required=("position",), fail=_fail)
    position = _vector(value["position"], where.at("position", line_of(value, "position")), 3)
    rotation = None
    if "rpy" in value:
        rpy = _vector(value["rpy"], where.at("rpy", line_of(value, "rpy")), 3, bound=100.0)
        rotation = rpy_matrix(rpy)
    elif "angle_tolerance" in value:
        raise DesignTaskError(
            where.at("angle_tolerance", line_of(value, "angle_tolerance")),
            "an angle tolerance needs an orientation: give 'rpy' too",
        )
    tol = _number(value, "tolerance", where, default=DEFAULT_TOLERANCE, positive=True)
    angle = _number(value, "angle_tolerance", where, default=DEFAULT_ANGLE_TOLERANCE, positive=True)
    return Goal(
        position=(float(position[0]), float(position[1]), float(position[2])),
        rotation=rotation,
        tolerance=float(tol or DEFAULT_TOLERANCE),
        angle_tolerance=float(angle or DEFAULT_ANGLE_TOLERANCE),
    )


def _obstacle(value: Any, where: Where) -> Obstacle:
    check_mapping(value, where, allowed=OBSTACLE_KEYS, required=("shape", "size"), fail=_fail)
    shape = value["shape"]
    here = where.at("shape", line_of(value, "shape"))
    if not isinstance(shape, str) or shape not in SHAPES:
        hint = did_you_mean(shape, SHAPES) if isinstance(shape, str) else ""
        raise DesignTaskError(
            here, f"expected one of {', '.join(SHAPES)}, got {kind_of(shape)}{hint}"
        )
    n = SHAPES[shape]
    raw = value["size"]
    size_at = where.at("size", line_of(value, "size"))
    if isinstance(raw, (int, float)) and not isinstance(raw, bool) and n == 1:
        raw = [raw]
    size = _vector(raw, size_at, n)
    if np.any(size <= 0):
        raise DesignTaskError(size_at, f"expected positive sizes, got {size.tolist()}")
    pose = _pose({k: v for k, v in value.items() if k in POSE_KEYS}, where)
    return Obstacle(shape=shape, size=tuple(float(s) for s in size), pose=pose)


def _constraints(value: Any, where: Where) -> Constraints:
    check_mapping(value, where, allowed=CONSTRAINT_KEYS, fail=_fail)
    max_dof = _int(value, "max_dof", where, 0)
    min_dof = _int(value, "min_dof", where, 0)
    if max_dof is not None and min_dof is not None and min_dof > max_dof:
        raise DesignTaskError(
            where.at("min_dof", line_of(value, "min_dof")),
            f"expected min_dof <= max_dof ({max_dof}), got {min_dof}",
        )
    margin: float | None = 1.0
    if "torque_margin" in value:
        margin = _number(value, "torque_margin", where, positive=True)
    return Constraints(
        max_dof=max_dof,
        min_dof=min_dof,
        max_mass=_number(value, "max_mass", where, positive=True),
        max_modules=_int(value, "max_modules", where, 2),
        collisions=_bool(value, "collisions", where, True),
        torque_margin=margin,
        joint_limits=_bool(value, "joint_limits", where, True),
    )


def _objective(value: Any, where: Where) -> Objective:
    check_mapping(value, where, allowed=OBJECTIVE_KEYS, fail=_fail)
    weights = {k: _number(value, k, where, low=0.0) for k in OBJECTIVE_KEYS if k in value}
    return Objective(**{k: float(v or 0.0) for k, v in weights.items()})


# ----------------------------------------------------------------------------- inventory
def _inventory(value: Any, where: Where, catalog: Catalog) -> tuple[InventoryItem, ...]:
    raw = _list(value, where, "modules", nonempty=True)
    items = []
    seen: dict[str, int] = {}
    for i, entry in enumerate(raw):
        here = where.at(f"[{i}]", line_of(raw, i))
        item = _item(entry, here, catalog)
        if item.module in seen:
            raise DesignTaskError(
                here.at("module"),
                f"module {item.module!r} is listed twice (first as inventory[{seen[item.module]}]);"
                " give one entry with a count",
            )
        seen[item.module] = i
        items.append(item)
    roles = {item.role for item in items}
    for role in ("base", "tool"):
        if role not in roles:
            raise DesignTaskError(
                where, f"expected at least one {role} module in the inventory, got none"
            )
    return tuple(items)


def _item(entry: Any, where: Where, catalog: Catalog) -> InventoryItem:
    if isinstance(entry, str):
        entry = {"module": entry}
    check_mapping(entry, where, allowed=ITEM_KEYS, required=("module",), fail=_fail)
    name = entry["module"]
    name_at = where.at("module", line_of(entry, "module"))
    if not isinstance(name, str) or not name:
        raise DesignTaskError(name_at, f"expected a module name, got {kind_of(name)}")
    if name not in catalog:
        raise DesignTaskError(
            name_at, f"unknown module {name!r}{did_you_mean(name, catalog.names())}"
        )
    try:
        module = catalog.get(name)
    except SpecError as e:
        raise DesignTaskError(name_at, e.problem) from None
    count = _int(entry, "count", where, 1)
    if count is None:
        count = 1
    if count > MAX_COUNT:
        raise DesignTaskError(
            where.at("count", line_of(entry, "count")),
            f"expected at most {MAX_COUNT}, got {count}",
        )
    if module.kind == "base" and count != 1:
        raise DesignTaskError(
            where.at("count", line_of(entry, "count")),
            f"a robot has one base: expected count 1 for base module {name!r}, got {count}",
        )
    raw_params = entry.get("params", {})
    params_at = where.at("params", line_of(entry, "params"))
    check_mapping(
        raw_params,
        params_at,
        allowed=[p.name for p in module.parameters],
        fail=_param_fail(module),
        what="parameter",
    )
    params = {}
    for key, raw in raw_params.items():
        decl = module.parameter(key)
        if decl is None:  # check_mapping allowed only declared names
            raise DesignTaskError(params_at.at(key), f"module {name!r} has no parameter {key!r}")
        params[key] = _param(decl, raw, params_at.at(key, line_of(raw_params, key)))
    return InventoryItem(module=name, count=count, params=params, role=module.kind)


def _param_fail(module: ModuleInfo) -> Any:
    def fail(where: Where, problem: str) -> ModrobotError:
        return DesignTaskError(where, f"module {module.name!r}: {problem}")

    return fail


def _param(decl: Parameter, raw: Any, where: Where) -> ParamSpec:
    if not isinstance(raw, dict):
        return _coerce(decl, raw, where)
    check_mapping(raw, where, allowed=PARAM_FORMS, fail=_fail, what="key")
    if ("choice" in raw) == ("range" in raw):
        raise DesignTaskError(
            where,
            "expected a value, {choice: [values]} or {range: [lo, hi]}, got a mapping "
            f"with {', '.join(sorted(raw)) or 'no keys'}",
        )
    if "choice" in raw:
        if "step" in raw:
            raise DesignTaskError(where.at("step", line_of(raw, "step")), "a step needs a range")
        values = raw["choice"]
        here = where.at("choice", line_of(raw, "choice"))
        if not isinstance(values, list) or not values:
            raise DesignTaskError(
                here, f"expected a non-empty list of values, got {kind_of(values)}"
            )
        coerced = tuple(
            _coerce(decl, v, here.at(f"[{i}]", line_of(values, i))) for i, v in enumerate(values)
        )
        return Choice(tuple(dict.fromkeys(coerced)))
    here = where.at("range", line_of(raw, "range"))
    if decl.type not in ("float", "int"):
        raise DesignTaskError(
            here,
            f"a range needs a number parameter; {decl.name!r} is {decl.describe()}: "
            "give {choice: [values]}",
        )
    bounds = _vector(raw["range"], here, 2, bound=1e12)
    lo = float(_coerce(decl, float(bounds[0]), here.at("[0]")))
    hi = float(_coerce(decl, float(bounds[1]), here.at("[1]")))
    if lo > hi:
        raise DesignTaskError(here, f"expected [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
    step = _number(raw, "step", where, positive=True)
    if decl.type == "int" and step is not None and not float(step).is_integer():
        raise DesignTaskError(
            where.at("step", line_of(raw, "step")), f"expected an integer step, got {step:g}"
        )
    return Range(lo, hi, step)


def _coerce(decl: Parameter, value: Any, where: Where) -> Any:
    try:
        return decl.coerce(value, where)
    except SpecError as e:
        raise DesignTaskError(e.where, e.problem) from None
