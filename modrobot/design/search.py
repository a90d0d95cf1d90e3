"""Design search: the best chains of a task's inventory, exactly where it can be done.

:func:`search` counts the task's :class:`~modrobot.design.space.Space` without
enumerating it. With ``method="auto"`` a space of at most the budget (default
:data:`ENUMERATE_MAX`) candidates is enumerated, every candidate evaluated (partial chains
that cannot reach the farthest goal pruned): the result is the optimum over the grid, and
says so (``exact``). A larger space is searched heuristically:

0. random candidates (:data:`SAMPLE` of the budget): a first look at the whole space,
   and designs for the local search to start from;
1. beam search over module sequences: the :data:`BEAM` best partial chains are extended
   by every part that mounts on them; each extension is scored by its best completion
   with a tool (evaluated: those are candidates too), and the best extensions form the
   next beam;
2. local search: every design one edit away (a variant changed, a module removed,
   inserted or swapped with its neighbour) from the best ones (:data:`CLIMB` at a time,
   in one batch), moving while it improves (up to half the budget left);
3. CMA-ES (the ``cma`` package) refines the ``Range`` parameters of the best module
   sequences found, each sequence's parameters in ``[0, 1]`` per range, snapped to the
   range's ``step`` when it has one (a third of the budget left; one strategy per
   sequence, their generations evaluated in one batch);
4. while budget is left, 1 to 3 again with a beam twice as wide (evaluations are
   cached: a wider beam spends the budget on candidates not seen yet), until a round
   finds nothing new.

Designs are ranked feasible first, by objective; infeasible ones by their total
violation (the sum of negative margins), then objective: when nothing is feasible, the
best-ranked one is the closest miss, and its tightest constraint is reported.

Same seed, same result, for any number of workers: evaluations are made in batches whose
contents depend only on earlier results, and the evaluator is deterministic.
"""

from __future__ import annotations

import bisect
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DesignError, MissingExtraError
from .candidate import Candidate, Part
from .space import Slot, Space
from .task import DesignTask, Range, load_task

if TYPE_CHECKING:
    from ..modules.catalog import Catalog
    from .evaluate import Evaluation
    from .parallel import Run

ENUMERATE_MAX = 20_000
"""Largest space ``method="auto"`` enumerates when no budget is given [candidates]."""
DEFAULT_BUDGET = 2_000
"""Evaluations of a heuristic search when no budget is given."""
BEAM = 8
"""Partial chains kept at each depth of the beam search."""
REFINE = 3
"""Module sequences whose ranges CMA-ES refines."""
TOP = 5
"""Designs a result keeps."""
SAMPLE = 0.2
"""Share of a heuristic search's budget spent first on random candidates."""
KEEP = 16
"""Best designs kept during a search (the local search climbs from them)."""
CLIMB = 4
"""Best designs the local search climbs from at once (their neighbours in one batch)."""
BATCH = 128
"""Candidates evaluated per batch and worker (the progress bar moves per batch)."""
AHEAD = 4
"""Batches the enumeration sends at once: the workers go on with the next while this
process takes a batch's results."""
METHODS = ("auto", "enumerate", "beam", "random")
BACKENDS = ("local", "ray")

Progress = Callable[[int, int, "Evaluation | None"], None]
"""Called after each batch with (evaluations done, budget, best design so far)."""


def rank(ev: Evaluation) -> tuple[Any, ...]:
    """The sort key of an evaluation: feasible first by objective; infeasible by total
    violation, then objective; ties broken by the candidate's description."""
    if ev.feasible:
        return (0, 0.0, _finite(ev.objective), ev.candidate.describe())
    return (1, violation(ev), _finite(ev.objective), ev.candidate.describe())


def violation(ev: Evaluation) -> float:
    """The sum of an evaluation's negative margins (0 when feasible)."""
    return float(sum(-_finite(m) for m in ev.margins.values() if not _finite(m) >= 0))


def _finite(x: float) -> float:
    x = float(x)
    return x if math.isfinite(x) else (1e18 if x > 0 or math.isnan(x) else -1e18)


@dataclass(frozen=True)
class SearchResult:
    """The outcome of a design search.

    Attributes:
        task: The task searched.
        best: The best designs, best first (at most ``top``; feasible ones first).
        evaluations: Candidates evaluated.
        space_size: Candidates in the space (counted, before reach pruning; ``None``:
            too many to count).
        exact: Every candidate of the space was evaluated or provably pruned, over a grid
            that is the whole space: ``best[0]`` is the optimum.
        method: ``enumerate``, ``beam`` or ``random``.
        seed: The seed.
        pruned: Partial chains cut because they cannot reach the farthest goal.
        elapsed: Wall time [s].
        tightest: When nothing is feasible: the tightest constraint of the closest design
            (``reach[0]``, ``mass``, ...), else ``None``.
        tightest_margin: Its margin (< 0).
    """

    task: DesignTask
    best: tuple[Evaluation, ...]
    evaluations: int
    space_size: int | None
    exact: bool
    method: str
    seed: int
    pruned: int = 0
    elapsed: float = 0.0
    tightest: str | None = None
    tightest_margin: float | None = None
    goal_distance: float = 0.0
    """Distance from the base to the farthest goal, less its tolerance [m]."""
    history: tuple[tuple[int, float], ...] = field(default=(), repr=False)
    """(evaluations, best rank's objective or violation) each time the best improved."""
    evaluating: float = 0.0
    """Wall time spent evaluating candidates [s] (the workers' start not counted)."""
    evaluating_cpu: float = 0.0
    """CPU time of the processes that evaluated them [s]."""
    batches: int = 0
    """Batches of candidates evaluated (each split among the workers)."""
    found_at: int = 0
    """Evaluations made when a design as good as the best (as feasible, its objective
    within 1e-9) was first evaluated: what the search needed (designs of equal objective
    rank by their description, so the best itself may come later)."""

    @property
    def rate(self) -> float:
        """Candidates evaluated per second of evaluation (wall time)."""
        return self.evaluations / self.evaluating if self.evaluating > 0 else 0.0

    @property
    def feasible(self) -> bool:
        """Whether a feasible design was found."""
        return bool(self.best) and self.best[0].feasible

    def summary(self) -> str:
        """One line for people: the best design, or why none can do the task."""
        how = "exact" if self.exact else f"{self.method} search"
        if self.feasible:
            ev = self.best[0]
            return (
                f"best design ({how}, {self.evaluations:,} evaluations): "
                f"{ev.candidate.describe()}, objective {ev.objective:.4g}"
            )
        return self.failure()

    def failure(self) -> str:
        """Why no design in the inventory can do the task (the tightest constraint)."""
        where = "in the inventory" if self.exact else f"found in {self.evaluations:,} evaluations"
        if not self.best:
            if self.tightest is not None:
                return (
                    f"no design {where} can do task {self.task.name!r}: tightest constraint "
                    f"{self.tightest}: the goal is {self.goal_distance:.3f} m from the base, "
                    "beyond the reach bound of every chain the inventory builds"
                )
            return (
                f"no design {where} can do task {self.task.name!r}: the inventory builds no chain"
            )
        ev = self.best[0]
        return (
            f"no design {where} can do task {self.task.name!r}: tightest constraint "
            f"{self.tightest} (margin {self.tightest_margin:.3g}) of the closest design, "
            f"{ev.candidate.describe()}"
        )


class _Book:
    """The evaluations made so far, the best ones, the budget and the progress."""

    def __init__(
        self,
        run: Run,
        budget: int,
        progress: Progress | None,
        top: int,
        batch: int = BATCH,
    ) -> None:
        self.run = run
        self.batch = batch
        """Candidates per batch: :data:`BATCH` per worker."""
        self.budget = budget
        self.progress = progress
        self.top = top
        self.seen: dict[tuple[Part, ...], Evaluation] = {}
        self.best: list[tuple[tuple[Any, ...], Evaluation]] = []
        self.history: list[tuple[int, float]] = []

    @property
    def left(self) -> int:
        """Evaluations left in the budget."""
        return self.budget - len(self.seen)

    def evaluate(self, candidates: Iterable[Candidate]) -> list[Evaluation | None]:
        """Evaluations of ``candidates`` (cached; ``None`` for those beyond the budget)."""
        wanted = list(candidates)
        new: list[Candidate] = []
        fresh: set[tuple[Part, ...]] = set()
        for c in wanted:
            k = c.key()
            if k not in self.seen and k not in fresh and len(new) < self.left:
                new.append(c)
                fresh.add(k)
        batches = [new[start : start + self.batch] for start in range(0, len(new), self.batch)]
        for evs in self.run.stream(batches):
            for ev in evs:
                self._add(ev)
            if self.progress is not None:
                self.progress(len(self.seen), self.budget, self.leader)
        return [self.seen.get(c.key()) for c in wanted]

    def _add(self, ev: Evaluation) -> None:
        self.seen[ev.candidate.key()] = ev
        key = rank(ev)
        if not self.best or key < self.best[0][0]:
            score = ev.objective if ev.feasible else violation(ev)
            self.history.append((len(self.seen), float(score)))
        if len(self.best) < self.top or key < self.best[-1][0]:
            bisect.insort(self.best, (key, ev), key=lambda kv: kv[0])
            del self.best[self.top :]

    @property
    def leader(self) -> Evaluation | None:
        """The best evaluation so far."""
        return self.best[0][1] if self.best else None

    def ranked(self) -> list[Evaluation]:
        """The best evaluations, best first."""
        return [ev for _, ev in self.best]


# ----------------------------------------------------------------------------- search
def search(
    task: DesignTask | str | Path,
    *,
    budget: int | None = None,
    seed: int = 0,
    workers: int = 1,
    backend: str = "local",
    method: str = "auto",
    progress: Progress | None = None,
    top: int = TOP,
    catalog: Catalog | None = None,
    evaluator: Callable[[Candidate], Evaluation] | None = None,
    address: str | None = None,
) -> SearchResult:
    """Search the designs of ``task``'s inventory for the best (see the module docstring).

    Args:
        task: The design task, or the path of its file.
        budget: Most candidates evaluated (default: the whole space when ``auto``
            enumerates it, else :data:`DEFAULT_BUDGET`).
        seed: Seed of the evaluator's IK and of the heuristic search.
        workers: Processes (or Ray actors) evaluating candidates.
        backend: ``local`` (a process pool when ``workers > 1``) or ``ray``.
        method: ``auto``, ``enumerate``, ``beam`` (the heuristic: random candidates,
            beam search, local search, CMA-ES) or ``random`` (the baseline).
        progress: Called after each batch of evaluations.
        top: Designs kept in the result.
        catalog: Where modules are looked up (default: the default catalog).
        evaluator: Evaluates one candidate (default: :class:`~.evaluate.Evaluator` of the
            task and seed); must be picklable for ``workers > 1``.
        address: Ray cluster address for ``backend="ray"`` (``None``: a local instance).

    Raises:
        DesignError: A bad method, backend, budget or worker count.
    """
    if method not in METHODS:
        raise DesignError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if backend not in BACKENDS:
        raise DesignError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if budget is not None and budget < 1:
        raise DesignError(f"--budget: expected at least 1 evaluation, got {budget}")
    if workers < 1:
        raise DesignError(f"--workers: expected at least 1, got {workers}")
    if top < 1:
        raise DesignError(f"top: expected at least 1 design, got {top}")
    started = time.perf_counter()
    if not isinstance(task, DesignTask):
        task = load_task(task, catalog)
    space = Space(task, catalog)
    size = space.size()
    if method == "auto":
        small = size is not None and size <= (budget or ENUMERATE_MAX)
        method = "enumerate" if small else "beam"
    if budget is None:
        budget = size if method == "enumerate" and size is not None else DEFAULT_BUDGET
    if evaluator is None:
        from .evaluate import Evaluator

        evaluator = Evaluator(task, catalog, seed=seed)
    from .parallel import runner

    with runner(evaluator, workers=workers, backend=backend, address=address) as run:
        book = _Book(run, budget, progress, max(top, KEEP), BATCH * workers)
        stats: dict[str, int] = {"pruned": 0}
        exact = False
        if method == "enumerate":
            exact = _enumerate(space, book, stats) and space.exact
        elif method == "beam":
            _heuristic(space, book, stats, seed)
        else:
            _random(space, book, seed)
        if progress is not None:  # the bar full: the rest of the budget was not needed
            progress(len(book.seen), len(book.seen), book.leader)
        cost = (run.seconds, run.cpu, run.calls)
    ranked = book.ranked()[:top]
    found_at = _found_at(book, ranked[0]) if ranked else len(book.seen)
    tightest, margin = None, None
    if not (ranked and ranked[0].feasible):
        if ranked:
            tightest = ranked[0].tightest
            margin = float(ranked[0].margins[tightest])
        elif stats["pruned"]:
            tightest = _farthest(task)
    return SearchResult(
        task=task,
        best=tuple(ranked),
        evaluations=len(book.seen),
        space_size=size,
        exact=exact,
        method=method,
        seed=seed,
        pruned=stats["pruned"],
        elapsed=time.perf_counter() - started,
        tightest=tightest,
        tightest_margin=margin,
        goal_distance=space.goal_distance,
        history=tuple(book.history),
        evaluating=cost[0],
        evaluating_cpu=cost[1],
        batches=cost[2],
        found_at=found_at,
    )


def _found_at(book: _Book, best: Evaluation) -> int:
    """How many evaluations were made when one as good as ``best`` was first made."""
    tol = 1e-9 * (1.0 + abs(_finite(best.objective)))
    for n, ev in enumerate(book.seen.values(), start=1):
        if (
            ev.feasible == best.feasible
            and abs(_finite(ev.objective) - _finite(best.objective)) <= tol
        ):
            return n
    return len(book.seen)


def _farthest(task: DesignTask) -> str:
    origin = task.base[:3, 3]
    far = max(
        range(len(task.goals)),
        key=lambda i: float(np.linalg.norm(np.asarray(task.goals[i].position) - origin)),
    )
    return f"reach[{far}]"


def _enumerate(space: Space, book: _Book, stats: dict[str, int]) -> bool:
    """Evaluate every candidate (pruned by reach); whether all fitted in the budget."""
    batch: list[Candidate] = []
    for c in space.candidates(prune=True, stats=stats):
        if book.left - len(batch) <= 0:
            book.evaluate(batch)
            return False
        batch.append(c)
        if len(batch) >= AHEAD * book.batch:
            book.evaluate(batch)
            batch = []
    book.evaluate(batch)
    return True


# ----------------------------------------------------------------------------- beam
def _completions(space: Space, chain: list[Part]) -> list[Candidate]:
    """``chain`` if it is a candidate, plus ``chain`` ended by each tool that mounts on
    it (the middle of the tool's grid)."""
    out = [Candidate(tuple(chain))] if space.complete(chain) else []
    by_slot: dict[int, list[Part]] = {}
    for slot, part in space.extensions(chain):
        if slot.module.end_effectors:
            by_slot.setdefault(slot.index, []).append(part)
    for parts in by_slot.values():
        tail = [*chain, parts[len(parts) // 2]]
        if space.complete(tail):
            out.append(Candidate(tuple(tail)))
    return out


def _heuristic(space: Space, book: _Book, stats: dict[str, int], seed: int) -> None:
    """Random candidates, beam search, local search from the best designs (up to half of
    what is left), CMA-ES on the best sequences (a third of what is left); again with a
    beam twice as wide while the budget lasts and a round finds new candidates."""
    _random(space, book, seed, int(SAMPLE * book.left), stream=11)
    width, rounds = BEAM, 0
    while book.left > 0:
        before = len(book.seen)
        _beam(space, book, stats if rounds == 0 else {"pruned": 0}, width)
        _local(space, book, book.left // 2)
        _refine(space, book, seed + rounds, max(book.left // 3, min(book.left, 12)))
        if len(book.seen) == before:
            return
        width, rounds = 2 * width, rounds + 1


def _beam(space: Space, book: _Book, stats: dict[str, int], width: int) -> None:
    beam: list[tuple[tuple[Any, ...], list[Part]]] = [
        ((2,), [p]) for b in space.bases for p in b.parts
    ]
    for _depth in range(space.max_modules - 1):
        if book.left <= 0 or not beam:
            return
        children: list[tuple[tuple[Any, ...], list[Part]]] = []
        seen: set[tuple[Part, ...]] = set()
        for parent_key, chain in beam:
            for _slot, part in space.extensions(chain):
                child = [*chain, part]
                if tuple(child) in seen:
                    continue
                seen.add(tuple(child))
                if space.hopeless(child):
                    stats["pruned"] += 1
                    continue
                children.append((parent_key, child))
        # every child's completions in one call (its batches sent at once); when the
        # budget runs out on the way, the children not evaluated score as unknown, and
        # the search stops at the next depth
        comps = [_completions(space, chain) for _, chain in children]
        flat = [c for cs in comps for c in cs]
        evs = dict(zip([c.key() for c in flat], book.evaluate(flat), strict=True))
        scored: list[tuple[tuple[Any, ...], list[Part]]] = []
        for (parent_key, chain), cs in zip(children, comps, strict=True):
            keys = [rank(e) for c in cs if (e := evs.get(c.key())) is not None]
            score = min(keys) if keys else (3, *parent_key[1:])
            if space.extensions(chain):
                scored.append((score, chain))
        scored.sort(key=lambda kc: kc[0])
        beam = scored[:width]


# ----------------------------------------------------------------------------- local
def _local(space: Space, book: _Book, budget: int) -> None:
    """Hill climbing: every neighbour (:meth:`Space.neighbours`) of the :data:`CLIMB` best
    designs not yet climbed from, in one batch, until none of the best designs kept has
    an untried neighbourhood or ``budget`` evaluations are spent."""
    stop = len(book.seen) + budget
    climbed: set[tuple[Part, ...]] = set()
    while book.left > 0 and len(book.seen) < stop:
        current = [e for e in book.ranked() if e.candidate.key() not in climbed][:CLIMB]
        if not current:
            return
        fresh: list[Candidate] = []
        keys: set[tuple[Part, ...]] = set()
        for ev in current:
            climbed.add(ev.candidate.key())
            for n in space.neighbours(ev.candidate):
                if n.key() not in book.seen and n.key() not in keys:
                    keys.add(n.key())
                    fresh.append(n)
        book.evaluate(fresh[: max(0, min(stop - len(book.seen), book.left))])


# ----------------------------------------------------------------------------- CMA-ES
def _refine(space: Space, book: _Book, seed: int, budget: int) -> None:
    """CMA-ES over the ``Range`` parameters of the best module sequences so far, within
    ``budget`` evaluations: one strategy per sequence, their generations evaluated
    together (one batch per round)."""
    if budget <= 0:
        return
    sequences: list[Candidate] = []
    shapes: set[tuple[tuple[str, tuple[tuple[str, Any], ...]], ...]] = set()
    for ev in book.ranked():
        shape = _shape(space, ev.candidate)
        if shape not in shapes and _ranges(space, ev.candidate):
            shapes.add(shape)
            sequences.append(ev.candidate)
        if len(sequences) >= REFINE:
            break
    if not sequences:
        return
    share = min(budget, book.left) // len(sequences)
    if share < 4:
        return
    runs = [_Cma(space, start, share, seed + 1000 * k) for k, start in enumerate(sequences)]
    while book.left > 0:
        live = [r for r in runs if not r.done()]
        if not live:
            return
        asked = [(r, *r.ask()) for r in live]
        new: set[tuple[Part, ...]] = set()
        for r, _, cands in asked:  # each strategy counts the candidates it adds
            for c in cands:
                if c.key() not in book.seen and c.key() not in new:
                    new.add(c.key())
                    r.spent += 1
        evs = book.evaluate([c for _, _, cands in asked for c in cands])
        if any(e is None for e in evs):
            return
        at = 0
        for r, xs, cands in asked:
            r.tell(xs, [e for e in evs[at : at + len(cands)] if e is not None])
            at += len(cands)


def _ranges(space: Space, cand: Candidate) -> list[tuple[int, str, Range]]:
    """The ``Range`` parameters of ``cand``: (part index, name, range)."""
    out = []
    for i, part in enumerate(cand.parts):
        slot = space.slot_of(part)
        for name in slot.continuous:
            spec = slot.item.params[name]
            if spec.hi > spec.lo:
                out.append((i, name, spec))
    return out


def _shape(space: Space, cand: Candidate) -> tuple[tuple[str, tuple[tuple[str, Any], ...]], ...]:
    """The candidate without its ``Range`` values: what CMA-ES does not change."""
    out = []
    for part in cand.parts:
        slot: Slot = space.slot_of(part)
        out.append((part.module, tuple((k, v) for k, v in part.params if k not in slot.continuous)))
    return tuple(out)


def _decode(
    cand: Candidate, ranges: Sequence[tuple[int, str, Range]], x: Sequence[float]
) -> Candidate:
    parts = [dict(p.params) for p in cand.parts]
    for (i, name, spec), u in zip(ranges, x, strict=True):
        value = spec.lo + min(max(float(u), 0.0), 1.0) * (spec.hi - spec.lo)
        if spec.step is not None:
            value = spec.lo + round((value - spec.lo) / spec.step) * spec.step
            value = min(value, spec.hi)
        parts[i][name] = round(value, 12)
    return Candidate(tuple(Part.of(p.module, d) for p, d in zip(cand.parts, parts, strict=True)))


class _Cma:
    """One CMA-ES strategy over the ``Range`` parameters of ``start``'s sequence, within
    ``budget`` new evaluations."""

    def __init__(self, space: Space, start: Candidate, budget: int, seed: int) -> None:
        cma = import_cma()

        self.start = start
        self.ranges = _ranges(space, start)
        self.budget = budget
        self.spent = 0
        x0 = []
        for i, name, spec in self.ranges:
            value = float(dict(start.parts[i].params)[name])
            x0.append((value - spec.lo) / (spec.hi - spec.lo))
        options = {
            "seed": seed % (2**31 - 1) + 1,
            "bounds": [0.0, 1.0],
            "verbose": -9,
            "maxfevals": budget,
            "popsize": max(6, 4 + int(3 * math.log(max(len(x0), 1)))),
        }
        x0 = [min(max(v, 0.0), 1.0) for v in x0]
        if len(x0) == 1:  # cma needs two dimensions: a dummy coordinate
            x0 = [*x0, 0.5]
        self.es = cma.CMAEvolutionStrategy(x0, 0.25, options)

    def done(self) -> bool:
        """Whether the strategy has stopped or spent its budget."""
        return bool(self.es.stop()) or self.spent >= self.budget

    def ask(self) -> tuple[list[Any], list[Candidate]]:
        """A generation: its points and their candidates."""
        xs = self.es.ask()
        return xs, [_decode(self.start, self.ranges, x[: len(self.ranges)]) for x in xs]

    def tell(self, xs: list[Any], evs: Sequence[Evaluation]) -> None:
        """The generation's evaluations."""
        self.es.tell(xs, [_scalar(e) for e in evs])


def import_cma() -> Any:
    """The ``cma`` package, imported without the plotting and statistics it would pull in
    (matplotlib, scipy.stats: most of its import time, none of it used by the strategy
    the search runs); what is imported already is used as it is.

    Raises:
        MissingExtraError: ``cma`` is not installed.
    """
    if "cma" in sys.modules:
        return sys.modules["cma"]
    held = [name for name in ("matplotlib", "scipy.stats") if name not in sys.modules]
    for name in held:  # None in sys.modules: its import raises ImportError, which cma allows
        sys.modules[name] = None  # type: ignore[assignment]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # cma's "Could not import matplotlib.pyplot"
            import cma
    except ImportError:
        raise MissingExtraError("design", "cma", "the heuristic design search") from None
    finally:
        for name in held:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]
    return cma


def _scalar(ev: Evaluation) -> float:
    if ev.feasible:
        return _finite(ev.objective)
    return 1e6 + 1e3 * violation(ev)


# ----------------------------------------------------------------------------- random
def _random(
    space: Space, book: _Book, seed: int, budget: int | None = None, stream: int = 7
) -> None:
    """Random candidates (:meth:`Space.random`) until ``budget`` (default: the whole
    budget) is spent: the baseline, and the heuristic's first look at the space."""
    rng = np.random.default_rng([seed, stream])
    misses = 0
    stop = len(book.seen) + (book.left if budget is None else min(budget, book.left))
    while len(book.seen) < stop and misses < 20:
        batch: list[Candidate] = []
        keys: set[tuple[Part, ...]] = set()
        want = min(book.batch, stop - len(book.seen))
        for _ in range(want * 4):
            c = space.random(rng)
            if c is None:
                break
            if c.key() not in book.seen and c.key() not in keys:
                keys.add(c.key())
                batch.append(c)
            if len(batch) >= want:
                break
        if not batch:
            misses += 1
            continue
        book.evaluate(batch)
