"""Module records: what the fast path needs of one module, read without composing a URDF.

A :class:`ModuleRecord` holds, for one module and one set of parameter values, its links
(mass, first and second moments of mass, collision shapes) and joints (placement, axis,
type), read from the module's own xacro expansion (one module alone: 1.4 to 3.8 ms for the
catalog's modules), and is compiled into a :class:`~modrobot.design.segment.Segment`.

A search asks for many values of a continuous parameter (CMA-ES never repeats one), and one
expansion per value would dominate the evaluation. So :class:`Records` can *fit* a segment
as a function of a module's continuous parameters: every number of it (placement entries,
axes, masses, moments of mass, shape sizes) is fitted over the parameter's interval on a
basis of polynomials of degree 3 and, for angles (unit ``rad``), also ``cos kx, sin kx``
(k = 1, 2), tensor products for several parameters. The fit is used only when it
reproduces fresh expansions at other points (the interval's ends among them) to 1e-12
relative; otherwise, and outside the interval, every value is expanded (and cached).
Masses, moments and placements of the catalog's modules are polynomial in lengths (a rod's
mass is its length times a density, its moment of inertia cubic in the length) and
trigonometric in twists, so they fit exactly; a module whose macro branches on a parameter
(``xacro:if``) inside the interval fails the check and is expanded instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np

from ..assembly.fragment import MOVABLE, Fragment
from ..assembly.xacro.expansion import Expander
from ..modules.module_info import ModuleInfo
from .segment import Segment, segment_of

FIT_TOLERANCE = 1e-12
"""Largest relative deviation of a fitted record from fresh expansions (scale: 1 + |y|)."""

MAX_EXACT = 20_000
"""Most exact (expanded) segments kept per :class:`Records` (a few kB each)."""

MAX_PARTS = 4096
"""Most segments kept by part (exact or fitted: a search's continuous values rarely
repeat, so this cache serves the discrete ones)."""

_EXPANDER = Expander(use_cache=False)
"""Expansions made for fits: not written to the disk cache (hundreds of one-off values)."""


@dataclass(frozen=True)
class Shape:
    """A collision shape of a link.

    Attributes:
        kind: ``box`` (dims: full extents), ``cylinder`` (radius, length along z) or
            ``sphere`` (radius,).
        dims: Sizes [m].
        placement: Pose of the shape's centre in the link frame, 4x4.
    """

    kind: str
    dims: tuple[float, ...]
    placement: np.ndarray


@dataclass(frozen=True)
class LinkRecord:
    """One link: mass [kg], first moment ``h = m c`` [kg m] and second moment of mass
    about the link origin (inertia tensor about the origin) [kg m^2], in the link frame."""

    name: str
    mass: float
    first: np.ndarray
    second: np.ndarray
    shapes: tuple[Shape, ...]


@dataclass(frozen=True)
class JointRecord:
    """One joint of a module, fixed or movable: child placement in the parent link frame
    (4x4) and unit axis (in the joint frame)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class ModuleRecord:
    """The kinematic and inertial content of one module expansion (local names)."""

    module: str
    root: str
    links: Mapping[str, LinkRecord]
    joints: tuple[JointRecord, ...]


# ----------------------------------------------------------------------------- parsing
def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF roll, pitch, yaw: ``Rz(y) Ry(p) Rx(r)``."""
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _floats(text: str | None, n: int, default: float = 0.0) -> list[float]:
    if not text:
        return [default] * n
    vals = [float(v) for v in text.split()]
    return vals if len(vals) == n else [default] * n


def _origin(el: Any) -> np.ndarray:
    out = np.eye(4)
    origin = el.find("origin") if el is not None else None
    if origin is not None:
        out[:3, 3] = _floats(origin.get("xyz"), 3)
        out[:3, :3] = rpy_matrix(*_floats(origin.get("rpy"), 3))
    return out


def _link(el: Any) -> LinkRecord:
    name = el.get("name", "")
    mass, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    inertial = el.find("inertial")
    if inertial is not None:
        pose = _origin(inertial)
        m_el, i_el = inertial.find("mass"), inertial.find("inertia")
        mass = float(m_el.get("value", "0")) if m_el is not None else 0.0
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: float(i_el.get(k, "0")) if i_el is not None else 0.0 for k in keys}
        tensor = np.array(
            [
                [v["ixx"], v["ixy"], v["ixz"]],
                [v["ixy"], v["iyy"], v["iyz"]],
                [v["ixz"], v["iyz"], v["izz"]],
            ]
        )
        rot, c = pose[:3, :3], pose[:3, 3]
        first = mass * c
        second = rot @ tensor @ rot.T + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
    shapes = []
    for col in el.findall("collision"):
        geom = col.find("geometry")
        if geom is None or len(geom) == 0:
            continue
        g = geom[0]
        if g.tag == "box":
            shapes.append(Shape("box", tuple(_floats(g.get("size"), 3)), _origin(col)))
        elif g.tag == "cylinder":
            dims = (float(g.get("radius", "0")), float(g.get("length", "0")))
            shapes.append(Shape("cylinder", dims, _origin(col)))
        elif g.tag == "sphere":
            shapes.append(Shape("sphere", (float(g.get("radius", "0")),), _origin(col)))
        # meshes carry no collision shape here (the catalog's modules use primitives)
    return LinkRecord(name, mass, first, second, tuple(shapes))


def _joint(el: Any) -> JointRecord:
    jtype = el.get("type", "fixed")
    axis = np.array([1.0, 0.0, 0.0])
    if jtype in MOVABLE:
        a = el.find("axis")
        if a is not None:
            axis = np.array(_floats(a.get("xyz"), 3, 0.0))
        axis = axis / np.linalg.norm(axis)
    parent, child = el.find("parent"), el.find("child")
    return JointRecord(
        el.get("name", ""),
        jtype,
        parent.get("link", "") if parent is not None else "",
        child.get("link", "") if child is not None else "",
        _origin(el),
        axis,
    )


def record_of(module: ModuleInfo, fragment: Fragment) -> ModuleRecord:
    """The record of one checked expansion (:func:`~modrobot.assembly.fragment.make_fragment`)."""
    links = {link.get("name", ""): _link(link) for link in fragment.links}
    joints = tuple(_joint(j) for j in fragment.joints)
    return ModuleRecord(module.name, fragment.root, links, joints)


def xacro_args(module: ModuleInfo, values: Mapping[str, Any]) -> dict[str, str]:
    """Macro arguments for validated ``values`` (defaults for the others)."""
    out = {}
    for p in module.parameters:
        out[p.name] = p.to_xacro(values.get(p.name, p.default))
    return out


# ----------------------------------------------------------------------------- fits
_POLY = ("poly",)
_TRIG = ("trig",)
_BOTH = ("poly", "trig")


def _basis_1d(kind: tuple[str, ...], x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Basis functions of one parameter at ``x`` (columns)."""
    cols = [np.ones_like(x)]
    if "poly" in kind:
        t = (2.0 * x - (lo + hi)) / (hi - lo)
        cols += [t, t * t, t * t * t]
    if "trig" in kind:
        cols += [np.cos(x), np.sin(x), np.cos(2.0 * x), np.sin(2.0 * x)]
    return np.stack(cols, axis=-1)


def _basis_scalar(kind: tuple[str, ...], x: float, lo: float, hi: float) -> list[float]:
    """:func:`_basis_1d` of one value, without array overhead."""
    out = [1.0]
    if "poly" in kind:
        t = (2.0 * x - (lo + hi)) / (hi - lo)
        out += [t, t * t, t * t * t]
    if "trig" in kind:
        c, s = math.cos(x), math.sin(x)
        out += [c, s, c * c - s * s, 2.0 * s * c]
    return out


def _nodes(n: int, lo: float, hi: float) -> np.ndarray:
    """``n`` Chebyshev points of the second kind on ``[lo, hi]`` (ends included)."""
    k = np.arange(n)
    return lo + (hi - lo) * 0.5 * (1.0 - np.cos(np.pi * k / max(n - 1, 1)))


@dataclass(frozen=True)
class Fit:
    """A record as a function of some parameters: ``vector = coef @ basis(x)``."""

    template: Segment
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    kinds: tuple[tuple[str, ...], ...]
    coef: np.ndarray

    def covers(self, x: Sequence[float]) -> bool:
        """Whether ``x`` lies in the fitted box."""
        return all(lo <= v <= hi for v, (lo, hi) in zip(x, self.bounds, strict=True))

    def features(self, x: Sequence[float]) -> np.ndarray:
        """The basis functions at ``x`` (their tensor product for several parameters)."""
        out: list[float] = [1.0]
        for v, (lo, hi), kind in zip(x, self.bounds, self.kinds, strict=True):
            one = _basis_scalar(kind, float(v), lo, hi)
            out = [a * b for a in out for b in one]
        return np.array(out)

    def __call__(self, x: Sequence[float]) -> Segment:
        return self.template.with_vector(self.coef @ self.features(x))


class Records:
    """Module records on demand: exact expansions (cached), or fits over the continuous
    parameters named in ``continuous`` (module -> parameter -> ``(lo, hi)``).

    Args:
        continuous: Per module, the parameters a search varies continuously and their
            intervals (as a task's ``Range`` gives them).
        expander: The expander of exact records (default: the shared, disk-cached one).
    """

    def __init__(
        self,
        continuous: Mapping[str, Mapping[str, tuple[float, float]]] | None = None,
        expander: Expander | None = None,
    ) -> None:
        self.continuous = {m: dict(p) for m, p in (continuous or {}).items()}
        self.expander = expander
        self._exact: dict[tuple[Any, ...], Segment] = {}
        self._fits: dict[tuple[Any, ...], Fit | None] = {}
        self._parts: dict[tuple[Any, ...], Segment] = {}
        self.expansions = 0
        """Expansions run by this object (exact misses and fit samples)."""

    def __getstate__(self) -> dict[str, Any]:  # workers rebuild their caches
        return {"continuous": self.continuous, "expander": None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["continuous"])  # type: ignore[misc]

    def exact(self, module: ModuleInfo, values: Mapping[str, Any]) -> Segment:
        """The segment of one expansion of ``module`` with ``values`` (validated)."""
        args = xacro_args(module, values)
        key = (module.name, module.content_hash, tuple(sorted(args.items())))
        hit = self._exact.get(key)
        if hit is not None:
            return hit
        if self.expander is None:
            from ..assembly import assembly

            self.expander = assembly._EXPANDER
        rec = segment_of(record_of(module, self.expander.fragment(module, args)))
        self.expansions += 1
        if len(self._exact) >= MAX_EXACT:
            self._exact.pop(next(iter(self._exact)))
        self._exact[key] = rec
        return rec

    def part(self, module: ModuleInfo, part: Any, catalog: Any, index: int = 0) -> Segment:
        """The segment of a candidate's part (validated; cached by part when exact)."""
        key = (module.content_hash, part)
        hit = self._parts.get(key)
        if hit is not None:
            return hit
        from .fastkin import part_values

        values = part_values(part, catalog, index)
        seg = self._get(module, values)[0]
        if len(self._parts) >= MAX_PARTS:
            self._parts.pop(next(iter(self._parts)))
        self._parts[key] = seg
        return seg

    def get(self, module: ModuleInfo, values: Mapping[str, Any]) -> Segment:
        """The segment of ``module`` with ``values``: from a fit when one covers them."""
        return self._get(module, values)[0]

    def _get(self, module: ModuleInfo, values: Mapping[str, Any]) -> tuple[Segment, bool]:
        ranges = self.continuous.get(module.name)
        if not ranges:
            return self.exact(module, values), True
        names = tuple(
            n for n in sorted(ranges) if ranges[n][1] > ranges[n][0] and module.parameter(n)
        )
        if not names:
            return self.exact(module, values), True
        fixed = tuple(sorted((k, repr(v)) for k, v in values.items() if k not in names))
        key = (module.name, module.content_hash, names, fixed)
        if key not in self._fits:
            self._fits[key] = self._fit(module, values, names, ranges)
        fit = self._fits[key]
        x = [float(values.get(n, _default(module, n))) for n in names]
        if fit is None or not fit.covers(x):
            return self.exact(module, values), True
        return fit(x), False

    def _sample(self, module: ModuleInfo, values: Mapping[str, Any]) -> Segment:
        self.expansions += 1
        return segment_of(record_of(module, _EXPANDER.fragment(module, xacro_args(module, values))))

    def _fit(
        self,
        module: ModuleInfo,
        values: Mapping[str, Any],
        names: tuple[str, ...],
        ranges: Mapping[str, tuple[float, float]],
    ) -> Fit | None:
        bounds = tuple((float(ranges[n][0]), float(ranges[n][1])) for n in names)
        kinds = []
        for name in names:
            unit = module.parameter(name)
            angle = unit is not None and (unit.unit or "") == "rad"
            kinds.append(_BOTH if angle else _POLY)
        kinds_t = tuple(kinds)
        sizes = [len(_basis_1d(k, np.zeros(1), 0.0, 1.0)[0]) for k in kinds_t]
        grids = [
            _nodes(n + 1, lo, hi) for n, (lo, hi) in zip(sizes, bounds, strict=True)
        ]  # one more point than functions: a least-squares fit that checks itself
        points = list(product(*grids))
        template: Segment | None = None
        rows, ys = [], []
        for x in points:
            rec = self._sample(module, {**values, **dict(zip(names, x, strict=True))})
            if template is None:
                template = rec
            elif rec.structure() != template.structure():
                return None
            ys.append(rec.vector())
        if template is None:
            return None
        fit = Fit(template, names, bounds, kinds_t, np.zeros((len(ys[0]), 1)))
        rows = [fit.features(x) for x in points]
        coef, *_ = np.linalg.lstsq(np.array(rows), np.array(ys), rcond=None)
        fit = Fit(template, names, bounds, kinds_t, coef.T)
        rng = np.random.default_rng(0)
        checks = [tuple(lo for lo, _ in bounds), tuple(hi for _, hi in bounds)]
        checks += [tuple(rng.uniform(lo, hi) for lo, hi in bounds) for _ in range(3)]
        for x in checks:
            rec = self._sample(module, {**values, **dict(zip(names, x, strict=True))})
            if rec.structure() != template.structure():
                return None
            y = rec.vector()
            if np.max(np.abs(fit.coef @ fit.features(x) - y) / (1.0 + np.abs(y))) > FIT_TOLERANCE:
                return None
        return fit


def _default(module: ModuleInfo, name: str) -> Any:
    p = module.parameter(name)
    return p.default if p is not None else 0.0
