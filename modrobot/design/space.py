"""The design space of a task: every serial chain its inventory can build.

A candidate is a chain ``base -> module -> ... -> module``: one base of the inventory,
then inventory modules each mounted on the previous one, the last one carrying an
end-effector frame (a tool). A module mounts on the previous one when one of that
module's output connectors fits its input connector (:meth:`Connector.mismatch
<modrobot.modules.module_info.Connector.mismatch>`, the check the assembler makes); an
item is used at most its ``count`` times, and the task's ``max_dof``/``min_dof``/
``max_modules`` bound the chains (both only grow along a chain, so the bound prunes); a
chain has at least one joint.

Each inventory item gives a grid of :class:`~modrobot.design.candidate.Part` s: the
product of its parameters' values (a fixed value; every value of a ``Choice``; a
``Range`` from ``lo`` by ``step`` to ``hi``, or :data:`COARSE` points without a step,
and then the grid is not the whole space: :attr:`Space.exact` is false).

Duplicates are never generated: a count of identical modules is a multiplicity, not
distinct copies, so two of them swapped is the same chain. One symmetry is pruned, as it
is provably equivalent: the axis ``a`` and ``-a`` of a joint module whose joint has
symmetric limits and whose geometry does not depend on the axis' sign
(:data:`SIGN_SYMMETRIC`): turning by ``q`` about ``-a`` is turning by ``-q`` about ``a``,
so both reach the same poses with the same link placements, masses and torques up to
sign; only the axis whose first non-zero component is positive is kept.

Partial chains are pruned by reach (:meth:`Space.candidates`): when the farthest goal is
beyond :func:`~modrobot.design.fastkin.reach_bound` of the chain so far plus the most the
modules still in the inventory could add (the longest of them, as many as
``max_modules`` leaves room for), no completion can reach it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from ..assembly.resolve import MAX_DOF, MAX_MODULES
from ..errors import DesignError
from ..modules.catalog import Catalog
from ..modules.module_info import ModuleInfo
from .candidate import Candidate, Part
from .task import Choice, DesignTask, InventoryItem, Range

COARSE = 3
"""Grid points of a ``Range`` without a ``step``: ``lo``, the middle and ``hi``."""

MAX_STATES = 50_000
"""Most states :meth:`Space.size` visits before it gives up counting."""

MAX_GRID = 10_000
"""Most parts one inventory item may give (the product of its parameters' grids)."""

SIGN_SYMMETRIC = {
    "revolute": "axis",
    "bare_revolute": "axis",
    "bare_continuous": "axis",
    "bare_prismatic": "axis",
}
"""Modules whose geometry does not depend on the sign of an axis parameter (the joint
turns or slides about it; nothing is placed along it): module -> parameter."""


class _TooMany(Exception):
    """Counting the space would take too long."""


def fits(parent: ModuleInfo, child: ModuleInfo) -> bool:
    """Whether ``child`` can mount on ``parent`` in a chain: one of ``parent``'s output
    connectors mates with ``child``'s input (as the assembler picks the first free output
    that fits)."""
    child_in = child.input
    return child_in is not None and any(o.mismatch(child_in) is None for o in parent.outputs)


def grid_values(spec: Any) -> tuple[Any, ...]:
    """The values a parameter spec takes in an enumeration (see the module docstring)."""
    if isinstance(spec, Choice):
        return tuple(spec.values)
    if isinstance(spec, Range):
        if spec.hi <= spec.lo:
            return (spec.lo,)
        if spec.step is None:
            return tuple(float(v) for v in np.linspace(spec.lo, spec.hi, COARSE))
        n = math.floor((spec.hi - spec.lo) / spec.step + 1e-9)
        values = [spec.lo + k * spec.step for k in range(n + 1)]
        if spec.hi - values[-1] > 1e-9 * max(1.0, abs(spec.hi)):
            values.append(spec.hi)
        return tuple(round(v, 12) for v in values)
    return (spec,)


def _canonical_sign(vector: Any) -> bool:
    """Whether the first non-zero component of ``vector`` is positive."""
    for v in vector:
        if v != 0:
            return bool(v > 0)
    return True


def _symmetric_limits(module: ModuleInfo) -> bool:
    for joint in module.joints:
        lo, hi = joint.limits.lower, joint.limits.upper
        if (lo is None) != (hi is None) or (lo is not None and hi is not None and lo != -hi):
            return False
    return True


@dataclass(frozen=True)
class Slot:
    """One inventory item as the space sees it.

    Attributes:
        index: Its place in the task's inventory.
        item: The inventory item.
        module: The module's metadata.
        parts: Every part it gives, in grid order (symmetric duplicates removed).
        continuous: Its parameters given as a ``Range`` (refined by a heuristic search).
    """

    index: int
    item: InventoryItem
    module: ModuleInfo
    parts: tuple[Part, ...]
    continuous: tuple[str, ...]

    @property
    def dof(self) -> int:
        """Actuated joints of one part."""
        return self.module.dof

    def admits(self, part: Part) -> bool:
        """Whether ``part`` is a variant of this item: its module, every parameter of the
        item set to an allowed value (in a ``Range``: any value within it)."""
        if part.module != self.module.name:
            return False
        values = dict(part.params)
        if set(values) != set(self.item.params):
            return False
        for name, spec in self.item.params.items():
            value = values[name]
            if isinstance(spec, Range):
                if not (isinstance(value, (int, float)) and spec.lo <= value <= spec.hi):
                    return False
            elif isinstance(spec, Choice):
                if value not in spec.values:
                    return False
            elif value != spec:
                return False
        return True


def _slot(index: int, item: InventoryItem, module: ModuleInfo) -> Slot:
    names = sorted(item.params)
    axes = [grid_values(item.params[n]) for n in names]
    sym = SIGN_SYMMETRIC.get(module.name)
    if sym is not None and sym in item.params and _symmetric_limits(module):
        k = names.index(sym)
        values = set(axes[k])
        axes[k] = tuple(
            v
            for v in axes[k]
            if _canonical_sign(v) or tuple(-float(c) + 0.0 for c in v) not in values
        )
    size = math.prod(len(a) for a in axes)
    if size > MAX_GRID:
        raise DesignError(
            f"inventory[{index}] ({item.module}): its parameters give {size:,} variants, "
            f"expected at most {MAX_GRID:,}: use fewer choices or a coarser step"
        )
    parts = tuple(
        Part.of(item.module, dict(zip(names, combo, strict=True)))
        for combo in itertools.product(*axes)
    )
    continuous = tuple(n for n in names if isinstance(item.params[n], Range))
    return Slot(index, item, module, parts, continuous)


class Space:
    """The valid chains of a task's inventory (see the module docstring).

    Args:
        task: The design task.
        catalog: Where the inventory's modules are looked up (default: the default one).
        reach_bound: Upper bound of the reach of a chain (default:
            :func:`modrobot.design.fastkin.reach_bound`), used to prune partial chains.
    """

    def __init__(
        self,
        task: DesignTask,
        catalog: Catalog | None = None,
        reach_bound: Callable[[Sequence[Part]], float] | None = None,
    ) -> None:
        self.task = task
        self.catalog = catalog or Catalog.default()
        slots = [
            _slot(i, item, self.catalog.get(item.module)) for i, item in enumerate(task.inventory)
        ]
        self.bases = tuple(s for s in slots if s.module.kind == "base")
        self.slots = tuple(s for s in slots if s.module.kind != "base")
        if not self.bases:
            raise DesignError(f"{task.name}: the inventory holds no base module")
        c = task.constraints
        total = min(1 + sum(s.item.count for s in self.slots), MAX_MODULES)
        self.max_modules = min(total, c.max_modules) if c.max_modules is not None else total
        self.max_dof = min(c.max_dof, MAX_DOF) if c.max_dof is not None else MAX_DOF
        self.min_dof = max(c.min_dof or 0, 1)  # a robot moves: at least one joint
        self._fits = {
            (a.module.name, b.module.name): fits(a.module, b.module)
            for a in (*self.bases, *self.slots)
            for b in self.slots
        }
        self._reach_bound = reach_bound
        self._extent: dict[Part, float] = {}
        self._slot_extent: dict[int, float] = {}
        self._order: list[int] | None = None
        origin = task.base[:3, 3]
        self.goal_distance = max(
            float(np.linalg.norm(np.asarray(g.position) - origin)) - g.tolerance for g in task.goals
        )
        """Distance from the base origin to the farthest goal, less its tolerance [m]."""

    # ------------------------------------------------------------------ structure
    @property
    def exact(self) -> bool:
        """Whether the grid is the whole space: no ``Range`` without a ``step``."""
        return not any(
            isinstance(spec, Range) and spec.step is None and spec.hi > spec.lo
            for s in (*self.bases, *self.slots)
            for spec in s.item.params.values()
        )

    def mounts(self, parent: ModuleInfo, slot: Slot) -> bool:
        """Whether ``slot``'s module mounts on ``parent``."""
        return self._fits.get((parent.name, slot.module.name), False)

    def is_complete(self, last: ModuleInfo, dof: int) -> bool:
        """Whether a chain ending at ``last`` with ``dof`` joints is a candidate."""
        return bool(last.end_effectors) and self.min_dof <= dof <= self.max_dof

    def size(self) -> int | None:
        """The number of candidates (exact, counted without enumerating them; before
        reach pruning, which depends on the goals), or ``None`` when counting would visit
        more than :data:`MAX_STATES` states (an inventory of many kinds, many of each)."""
        n = len(self.slots)
        states = [0]

        @cache
        def count(last: int, left: tuple[int, ...], dof: int, modules: int) -> int:
            states[0] += 1
            if states[0] > MAX_STATES:
                raise _TooMany
            module = self.slots[last].module if last >= 0 else None
            total = 1 if module is not None and self.is_complete(module, dof) else 0
            if modules >= self.max_modules:
                return total
            parent = module
            for j in range(n):
                slot = self.slots[j]
                if left[j] == 0 or dof + slot.dof > self.max_dof:
                    continue
                if parent is not None and not self.mounts(parent, slot):
                    continue
                rest = (*left[:j], left[j] - 1, *left[j + 1 :])
                total += len(slot.parts) * count(j, rest, dof + slot.dof, modules + 1)
            return total

        left0 = tuple(s.item.count for s in self.slots)
        total = 0
        try:
            total = self._count_from_bases(count, left0)
        except (_TooMany, RecursionError):
            return None
        finally:
            count.cache_clear()
        return total

    def _count_from_bases(self, count: Callable[..., int], left0: tuple[int, ...]) -> int:
        total = 0
        for base in self.bases:
            # the first module mounts on the base: count with the base as the parent
            for j, slot in enumerate(self.slots):
                if left0[j] == 0 or slot.dof > self.max_dof or self.max_modules < 2:
                    continue
                if not self.mounts(base.module, slot):
                    continue
                rest = (*left0[:j], left0[j] - 1, *left0[j + 1 :])
                total += len(base.parts) * len(slot.parts) * count(j, rest, slot.dof, 2)
        return total

    # ------------------------------------------------------------------ reach
    def _bound(self, parts: Sequence[Part]) -> float:
        if self._reach_bound is None:
            from .fastkin import reach_bound

            limits = self.task.constraints.joint_limits
            bound = reach_bound(parts, self.catalog, limits=limits)
        else:
            bound = self._reach_bound(parts)
        return float(bound)

    def extent(self, part: Part) -> float:
        """The most ``part`` adds to the reach bound of a chain [m]: the bound is a sum
        module by module, so this is its bound after a base, less that base's."""
        if part not in self._extent:
            base = self.bases[0].parts[0]
            self._extent[part] = max(0.0, self._bound([base, part]) - self._bound([base]))
        return self._extent[part]

    def slot_extent(self, slot: Slot) -> float:
        """The most one part of ``slot`` adds to a chain's reach bound [m]."""
        if slot.index not in self._slot_extent:
            self._slot_extent[slot.index] = max(self.extent(p) for p in slot.parts)
        return self._slot_extent[slot.index]

    def bound(self, chain: Sequence[Part]) -> float:
        """:func:`~modrobot.design.fastkin.reach_bound` of ``chain`` [m], from the
        bounds of its parts."""
        return self._bound([chain[0]]) + sum(self.extent(p) for p in chain[1:])

    def rest_bound(self, left: Sequence[int], room: int) -> float:
        """The most ``room`` more modules could add to a chain's reach bound, ``left[j]``
        of them still owned of ``slots[j]`` [m]: the longest first."""
        if self._order is None:
            self._order = sorted(
                range(len(self.slots)), key=lambda j: -self.slot_extent(self.slots[j])
            )
        total = 0.0
        for j in self._order:
            if room <= 0:
                break
            take = min(left[j], room)
            if take > 0:  # an extent may be inf (a prismatic joint free of its limits)
                total += take * self.slot_extent(self.slots[j])
            room -= take
        return total

    def hopeless(self, chain: Sequence[Part]) -> bool:
        """Whether no completion of ``chain`` (nor ``chain`` itself) can reach the
        farthest goal."""
        used = self.used(chain)
        left = [s.item.count - used[s.index] for s in self.slots]
        room = self.max_modules - len(chain)
        return self.bound(chain) + self.rest_bound(left, room) < self.goal_distance

    # ------------------------------------------------------------------ enumeration
    def candidates(
        self, prune: bool = True, stats: dict[str, int] | None = None
    ) -> Iterator[Candidate]:
        """Every candidate, depth first in inventory order (the same order every run).

        Args:
            prune: Skip partial chains that cannot reach the farthest goal.
            stats: Filled with ``pruned``: the chains cut by reach (partial ones, whose
                completions are all out of reach, and complete ones out of reach).
        """
        counts = stats if stats is not None else {}
        counts.setdefault("pruned", 0)
        need = self.goal_distance
        rest = self.rest_bound

        def walk(
            chain: list[Part], last: ModuleInfo, left: list[int], dof: int, bound: float
        ) -> Iterator[Candidate]:
            if len(chain) > 1 and self.is_complete(last, dof):
                if prune and bound < need:
                    counts["pruned"] += 1
                else:
                    yield Candidate(tuple(chain))
            if len(chain) >= self.max_modules or not last.outputs:
                return
            for j, slot in enumerate(self.slots):
                if left[j] == 0 or dof + slot.dof > self.max_dof or not self.mounts(last, slot):
                    continue
                left[j] -= 1
                for part in slot.parts:
                    chain.append(part)
                    grown = bound + self.extent(part) if prune else 0.0
                    room = self.max_modules - len(chain)
                    if prune and grown + rest(left, room) < need:
                        counts["pruned"] += 1
                    else:
                        yield from walk(chain, slot.module, left, dof + slot.dof, grown)
                    chain.pop()
                left[j] += 1

        for base in self.bases:
            for part in base.parts:
                start = self._bound([part]) if prune else 0.0
                left = [s.item.count for s in self.slots]
                yield from walk([part], base.module, left, 0, start)

    # ------------------------------------------------------------------ moves
    def extensions(self, chain: Sequence[Part]) -> list[tuple[Slot, Part]]:
        """The parts that can mount at the end of ``chain`` (counts and dof allowing)."""
        last = self.catalog.get(chain[-1].module)
        if len(chain) >= self.max_modules or not last.outputs:
            return []
        used = self.used(chain)
        dof = self.dof(chain)
        out: list[tuple[Slot, Part]] = []
        for slot in self.slots:
            if used[slot.index] >= slot.item.count or dof + slot.dof > self.max_dof:
                continue
            if self.mounts(last, slot):
                out.extend((slot, p) for p in slot.parts)
        return out

    def used(self, chain: Sequence[Part]) -> dict[int, int]:
        """How many parts of each inventory item ``chain`` uses, by inventory index."""
        index = {s.module.name: s.index for s in (*self.bases, *self.slots)}
        out = {s.index: 0 for s in (*self.bases, *self.slots)}
        for p in chain:
            out[index[p.module]] += 1
        return out

    def dof(self, chain: Sequence[Part]) -> int:
        """Actuated joints of ``chain``."""
        return sum(self.catalog.get(p.module).dof for p in chain)

    def complete(self, chain: Sequence[Part]) -> bool:
        """Whether ``chain`` is a candidate."""
        return len(chain) > 1 and self.is_complete(
            self.catalog.get(chain[-1].module), self.dof(chain)
        )

    def valid(self, chain: Sequence[Part]) -> bool:
        """Whether ``chain`` is a candidate of this space: a base first, each part of
        the inventory mounting on the previous one, counts, DoF and length within the
        bounds, an end-effector frame at the end."""
        if len(chain) < 2 or len(chain) > self.max_modules:
            return False
        slots = {s.module.name: s for s in (*self.bases, *self.slots)}
        base = slots.get(chain[0].module)
        if base is None or base.module.kind != "base" or not base.admits(chain[0]):
            return False
        used: dict[str, int] = {}
        last = slots[chain[0].module].module
        for part in chain[1:]:
            slot = slots.get(part.module)
            if slot is None or slot.module.kind == "base" or not self.mounts(last, slot):
                return False
            used[part.module] = used.get(part.module, 0) + 1
            if used[part.module] > slot.item.count or not slot.admits(part):
                return False
            last = slot.module
        return self.complete(chain)

    def neighbours(self, cand: Candidate) -> list[Candidate]:
        """The candidates one edit away from ``cand``: a part changed to another variant
        of its module, a part removed, a part of the inventory inserted, two neighbours
        swapped (each kept when :meth:`valid`), in a fixed order."""
        parts = list(cand.parts)
        out: dict[tuple[Part, ...], None] = {}

        def keep(chain: list[Part]) -> None:
            key = tuple(chain)
            if key != cand.parts and key not in out and self.valid(chain):
                out[key] = None

        for i, part in enumerate(parts):
            for other in self.slot_of(part).parts:
                keep([*parts[:i], other, *parts[i + 1 :]])
        for i in range(1, len(parts)):
            keep(parts[:i] + parts[i + 1 :])
        for i in range(1, len(parts) + 1):
            for slot in self.slots:
                for other in slot.parts:
                    keep([*parts[:i], other, *parts[i:]])
        for i in range(1, len(parts) - 1):
            keep([*parts[:i], parts[i + 1], parts[i], *parts[i + 2 :]])
        return [Candidate(k) for k in out]

    def slot_of(self, part: Part) -> Slot:
        """The slot that gives ``part``."""
        return next(s for s in (*self.bases, *self.slots) if s.module.name == part.module)

    def random(self, rng: np.random.Generator, tries: int = 64) -> Candidate | None:
        """A random candidate: a random walk from a random base, stopping at each
        complete chain with probability 1/2 (``None`` if ``tries`` walks found none)."""
        for _ in range(tries):
            base = self.bases[int(rng.integers(len(self.bases)))]
            chain = [base.parts[int(rng.integers(len(base.parts)))]]
            while True:
                if self.complete(chain) and (rng.random() < 0.5 or not self.extensions(chain)):
                    return Candidate(tuple(chain))
                moves = self.extensions(chain)
                if not moves:
                    break
                slots = list(dict.fromkeys(s.index for s, _ in moves))
                pick = slots[int(rng.integers(len(slots)))]
                parts = [p for s, p in moves if s.index == pick]
                chain.append(parts[int(rng.integers(len(parts)))])
        return None
