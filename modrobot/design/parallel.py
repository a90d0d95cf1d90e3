"""Evaluating candidates in parallel: in this process, a process pool, or Ray actors.

:func:`runner` returns a context manager that yields a :class:`Run`:
``run(candidates) -> evaluations`` (in the candidates' order, whatever finishes first),
which counts the wall and CPU time spent evaluating. Each worker holds its own copy of
the evaluator (picklable, with its caches), so a candidate's evaluation does not depend
on which worker made it: a search gives the same result for any number of workers.
With ``workers=N`` on this machine, this process is one of the workers (its evaluator
already warm, its share not sent anywhere) and a pool of ``N - 1`` processes, started
once and kept for the whole search, the others.

Workers receive pieces of batches, not candidates. With the local pool, every batch (a
stream of them: all the batches a search knows in advance) is cut into pieces, each of
candidates the evaluator batches together (:func:`pieces`: one topology, which several
module sequences can share; a group cut only where that shortens the batch on the
workers), and the work is shared as it frees: the pool's workers are kept fed with the
next pieces, and this process takes the next piece whenever it is free (of a later batch
when the current one's are all taken), so no process waits for the slowest share of a
batch. Ray actors take one share of each batch (:func:`split`: a module sequence's
candidates dealt among them when they are many, else sent whole to one). A piece or a
share is evaluated with the evaluator's ``many`` when it has one
(:meth:`~.evaluate.Evaluator.many`: the candidates of one topology in one IK batch, two
to four times as many per second as one by one; its results are those of one-by-one
calls, so the cut changes nothing).

``backend="ray"`` starts Ray as training does
(:func:`modrobot.learning.rollout.ray_backend.connect`: a local instance, or the cluster
at ``address``) and shuts it down after the search when it started it.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from ..errors import DesignError

if TYPE_CHECKING:
    from .candidate import Candidate
    from .evaluate import Evaluation


Pipeline = Callable[[Sequence[Sequence["Candidate"]]], Iterator[tuple[list["Evaluation"], float]]]
"""Evaluates batches one after the other, each batch's (evaluations, CPU seconds)."""

MIN_SHARE = 16
"""A batch's fixed cost, in candidates: a module sequence of fewer than this many
candidates per worker goes whole to one worker (see :func:`split`)."""


class Run:
    """Evaluates candidates, returning their evaluations in order (``run(candidates)``),
    and counts what it costs.

    Attributes:
        calls: Batches evaluated.
        evaluations: Candidates evaluated.
        seconds: Wall time spent evaluating [s] (the workers' start not counted).
        cpu: CPU time of the processes that evaluated [s] (the workers', not this
            process's waiting): ``evaluations / cpu`` is what one free core does,
            whatever else runs on the machine.
    """

    def __init__(
        self,
        evaluate: Callable[[Sequence[Candidate]], tuple[list[Evaluation], float]],
        pipeline: Pipeline | None = None,
    ):
        self._evaluate = evaluate
        self._pipeline = pipeline
        self.calls = 0
        self.evaluations = 0
        self.seconds = 0.0
        self.cpu = 0.0

    def __call__(self, candidates: Sequence[Candidate]) -> list[Evaluation]:
        start = time.perf_counter()
        out, cpu = self._evaluate(candidates)
        self.seconds += time.perf_counter() - start
        self.cpu += cpu
        self.calls += 1
        self.evaluations += len(out)
        return out

    def stream(self, batches: Sequence[Sequence[Candidate]]) -> Iterator[list[Evaluation]]:
        """The evaluations of each of ``batches``, batch after batch, as ``run(batch)``
        gives them; with workers, the whole stream is handed out at once (the local
        pool's pieces as the workers free, Ray's shares of every batch sent), so that the
        workers go on with the next batches while this process takes a batch's results
        (batches whose contents are known in advance: the enumeration's). The wall time
        counted is the whole stream's, the caller's work between batches included."""
        if self._pipeline is None or len(batches) < 2:
            for batch in batches:
                yield self(batch)
            return
        start = time.perf_counter()
        try:
            for out, cpu in self._pipeline(batches):
                self.cpu += cpu
                self.calls += 1
                self.evaluations += len(out)
                yield out
        finally:
            self.seconds += time.perf_counter() - start


_WORKER: dict[str, Any] = {}
"""The evaluator of a pool worker process (set by its initializer)."""


def _init(evaluator: Any) -> None:
    from .evaluate import warm

    warm()  # the compiled kernels loaded now, not on the worker's first piece
    _WORKER["evaluator"] = evaluator


def _ready(_: int) -> int:
    time.sleep(0.1)  # long enough for another worker to take the next
    return os.getpid()


def _evaluate_chunk(candidates: Sequence[Candidate]) -> tuple[list[Evaluation], float]:
    return timed_batch(_WORKER["evaluator"], candidates)


def evaluate_batch(evaluator: Any, candidates: Sequence[Candidate]) -> list[Evaluation]:
    """``evaluator.many(candidates)`` when the evaluator has it, else one call each."""
    many = getattr(evaluator, "many", None)
    if many is not None:
        return list(many(list(candidates)))
    return [evaluator(c) for c in candidates]


def timed_batch(evaluator: Any, candidates: Sequence[Candidate]) -> tuple[list[Evaluation], float]:
    """:func:`evaluate_batch` and the CPU time it took this process [s]."""
    start = time.process_time()
    out = evaluate_batch(evaluator, candidates)
    return out, time.process_time() - start


def split(candidates: Sequence[Candidate], n: int) -> tuple[list[list[Candidate]], list[int]]:
    """``candidates`` in ``n`` shares, and the order that puts the shares' concatenated
    evaluations back in the candidates' order. A share is evaluated in one batch per
    module sequence, and a batch's cost is about :data:`MIN_SHARE` candidates' worth
    fixed plus its candidates: a sequence of at least ``n * MIN_SHARE`` candidates is
    dealt one by one among the shares (about ``1/n`` of it each); a smaller one goes
    whole to the share that costs least so far (largest first), rather than being cut
    into batches that each pay the fixed part. Each share is sorted by module sequence
    (stable); empty shares are left out (a batch of one small sequence is one share)."""
    n = max(1, min(n, len(candidates)))
    groups: dict[tuple[str, ...], list[int]] = {}
    for i, c in enumerate(candidates):
        groups.setdefault(c.modules, []).append(i)
    dealt: list[list[int]] = [[] for _ in range(n)]
    cost = [0.0] * n
    ordered = sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0]))
    for _, members in ordered:
        if len(members) >= n * MIN_SHARE:
            for w in range(n):
                dealt[w] += members[w::n]
                cost[w] += MIN_SHARE + len(members[w::n])
        else:
            w = min(range(n), key=lambda k: (cost[k], k))
            dealt[w] += members
            cost[w] += MIN_SHARE + len(members)
    dealt = [sorted(part, key=lambda i: (candidates[i].modules, i)) for part in dealt]
    dealt = [part for part in dealt if part]
    parts = [[candidates[i] for i in part] for part in dealt]
    back = [0] * len(candidates)
    for at, i in enumerate(i for part in dealt for i in part):
        back[i] = at
    return parts, back


PIECE = 128
"""Most candidates in one piece of work handed to a worker (see :func:`pieces`)."""


def _makespan(parts: Sequence[Sequence[int]], n: int) -> float:
    """The longest of ``n`` workers' loads when ``parts`` go largest first to the least
    loaded, a part costing :data:`MIN_SHARE` plus its candidates."""
    loads = [0.0] * n
    for part in sorted(parts, key=len, reverse=True):
        w = loads.index(min(loads))
        loads[w] += MIN_SHARE + len(part)
    return max(loads)


def pieces(
    candidates: Sequence[Candidate],
    n: int,
    key: Callable[[Candidate], Hashable] | None = None,
) -> list[list[int]]:
    """The indices of ``candidates`` in pieces of work for ``n`` workers, each piece
    candidates of one group, in module-sequence order (stable). A group is what the
    evaluator batches together (``key``: its ``batch_key``, the candidates' topology, so
    several module sequences can share a group; default: the module sequence). A piece
    costs a fixed part (:data:`MIN_SHARE` candidates' worth: the IK's iterations, the
    collider set-up) plus its candidates, so a group is cut only where that shortens
    the batch: starting from whole groups, the largest piece is halved while the
    batch's makespan on ``n`` workers (largest first to the least loaded) falls or stays
    (the shortest cut kept), and pieces are cut to at most :data:`PIECE`. Every index is
    in exactly one piece."""
    groups: dict[Hashable, list[int]] = {}
    for i, c in enumerate(candidates):
        groups.setdefault(c.modules if key is None else key(c), []).append(i)
    out: list[list[int]] = []
    ordered = [sorted(m, key=lambda i: (candidates[i].modules, i)) for m in groups.values()]
    for members in sorted(ordered, key=lambda m: candidates[m[0]].modules):
        cuts = -(-len(members) // PIECE)
        out += [
            members[k * len(members) // cuts : (k + 1) * len(members) // cuts] for k in range(cuts)
        ]
    # through ties: halving one of two equal largest pieces leaves the makespan as it
    # was, halving the other shortens it; the best cut seen is kept
    best, best_span = out, _makespan(out, n)
    span = best_span
    while n > 1 and out:
        big = max(range(len(out)), key=lambda k: len(out[k]))
        part = out[big]
        if len(part) < 2 * MIN_SHARE:
            break
        half = len(part) // 2
        trial = [*out[:big], part[:half], part[half:], *out[big + 1 :]]
        trial_span = _makespan(trial, n)
        if trial_span > span:
            break
        out, span = trial, trial_span
        if span < best_span:
            best, best_span = out, span
    return best


def _scheduled(
    pool: ProcessPoolExecutor,
    others: int,
    evaluator: Any,
    batches: Sequence[Sequence[Candidate]],
    workers: int,
) -> Iterator[tuple[list[Evaluation], float]]:
    """Each batch's (evaluations in its order, CPU seconds), batch after batch, the work
    shared as it frees: every batch is cut into :func:`pieces`, taken in order (a
    batch's largest first). A pool worker that finishes a piece gets the next at once
    (from the pool's result thread); this process takes the next whenever it is free (its
    own before feeding the pool), of a later batch if every piece of the current one is
    taken. So no process waits for the slowest share of a batch, and
    none waits while another holds work queued for it."""
    import threading
    from collections import deque
    from concurrent.futures import Future

    key = getattr(evaluator, "batch_key", None)
    plan = [pieces(cands, workers, key) for cands in batches]
    done: list[list[Any]] = [[None] * len(p) for p in plan]
    # a batch's largest pieces first: the last ones to be taken are the shortest
    queue = deque(
        (b, k) for b, p in enumerate(plan) for k in sorted(range(len(p)), key=lambda k: -len(p[k]))
    )
    flying: dict[Future[tuple[list[Evaluation], float]], tuple[int, int]] = {}
    landed: list[tuple[Future[tuple[list[Evaluation], float]], int, int]] = []
    lock = threading.Condition(threading.RLock())
    stop = [False]

    def items(b: int, k: int) -> list[Candidate]:
        return [batches[b][i] for i in plan[b][k]]

    def feed() -> None:  # one piece in flight per pool worker (the lock held)
        while not stop[0] and queue and len(flying) < others:
            b, k = queue.popleft()
            f = pool.submit(_evaluate_chunk, items(b, k))
            flying[f] = (b, k)
            f.add_done_callback(finished)

    def finished(f: Future[tuple[list[Evaluation], float]]) -> None:
        with lock:
            b, k = flying.pop(f)
            landed.append((f, b, k))
            try:
                feed()
            except (BrokenProcessPool, RuntimeError):  # the pool broke or shuts down
                stop[0] = True
            lock.notify_all()

    def land() -> None:  # the lock held
        while landed:
            f, b, k = landed.pop()
            done[b][k] = f.result()  # raises what the worker raised

    try:
        for b, parts in enumerate(plan):
            while True:
                with lock:
                    land()
                    if all(d is not None for d in done[b]):
                        feed()
                        break
                    # this process's piece first: a batch of one piece is not sent away
                    # while this process waits for it
                    mine = queue.popleft() if queue else None
                    feed()
                    if mine is None:
                        lock.wait_for(lambda: bool(landed) or not flying)
                        if not landed and not flying:
                            raise BrokenProcessPool("no piece left in flight")
                        continue
                at, k = mine
                done[at][k] = timed_batch(evaluator, items(at, k))
            cpu = 0.0
            evaluations: list[Evaluation | None] = [None] * len(batches[b])
            for k, d in enumerate(done[b]):
                evs, seconds = d
                cpu += seconds
                for i, ev in zip(parts[k], evs, strict=True):
                    evaluations[i] = ev
            done[b] = []
            yield [ev for ev in evaluations if ev is not None], cpu  # every one set
    except BrokenProcessPool:
        raise DesignError(
            "--workers: a worker process died (killed, or out of memory); run again, "
            "or with fewer workers"
        ) from None
    finally:
        with lock:
            stop[0] = True
            for f in list(flying):
                f.cancel()


def _gather(
    parts: Iterable[tuple[list[Evaluation], float]], back: list[int]
) -> tuple[list[Evaluation], float]:
    """The shares' evaluations in the candidates' order, and their CPU time."""
    flat: list[Evaluation] = []
    cpu = 0.0
    for evs, seconds in parts:
        flat.extend(evs)
        cpu += seconds
    return [flat[at] for at in back], cpu


@contextmanager
def runner(
    evaluator: Callable[[Candidate], Evaluation],
    *,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
) -> Iterator[Run]:
    """A function that evaluates candidates with ``workers`` workers of ``backend``.

    Raises:
        DesignError: An unknown backend, or Ray cannot be started or joined.
    """
    from .evaluate import warm

    warm()  # loaded (compiled, the first time after install) before any timed batch
    if backend == "local" and workers <= 1:
        yield Run(lambda cands: timed_batch(evaluator, cands))
    elif backend == "local":
        with _pool(evaluator, workers) as run:
            yield run
    elif backend == "ray":
        with _ray(evaluator, workers, address) as run:
            yield run
    else:
        raise DesignError(f"--backend: expected local or ray, got {backend!r}")


@contextmanager
def _pool(evaluator: Any, workers: int) -> Iterator[Run]:
    """``workers - 1`` processes and this one (which evaluates the first share)."""
    context = multiprocessing.get_context("spawn")  # no fork of a process with threads
    others = workers - 1
    pool = ProcessPoolExecutor(others, mp_context=context, initializer=_init, initargs=(evaluator,))
    try:
        try:  # start every worker now: the first batch is not slowed by their start
            started: set[int] = set()
            for _ in range(100):
                started.update(pool.map(_ready, range(others)))
                if len(started) >= others:
                    break
        except BrokenProcessPool:
            raise DesignError(
                "--workers: the worker processes did not start (out of memory?); run again, "
                "or with fewer workers"
            ) from None

        def pipeline(
            batches: Sequence[Sequence[Candidate]],
        ) -> Iterator[tuple[list[Evaluation], float]]:
            return _scheduled(pool, others, evaluator, batches, workers)

        def run(cands: Sequence[Candidate]) -> tuple[list[Evaluation], float]:
            (out,) = pipeline([cands])
            return out

        yield Run(run, pipeline)
    finally:
        pool.shutdown(cancel_futures=True)


@contextmanager
def _ray(evaluator: Any, workers: int, address: str | None) -> Iterator[Run]:
    from ..errors import LearningError
    from ..learning.rollout.ray_backend import connect, import_ray

    try:
        ray = import_ray()
        started = connect(address)
    except LearningError as e:
        raise DesignError(str(e)) from None

    @ray.remote(num_cpus=1)
    class _Worker:  # pragma: no cover - runs in Ray's worker processes
        def __init__(self, evaluator: Any) -> None:
            from .evaluate import warm

            warm()
            self.evaluator = evaluator

        def run(self, cands: Sequence[Candidate]) -> tuple[list[Evaluation], float]:
            return timed_batch(self.evaluator, cands)

    try:
        ref = ray.put(evaluator)
        actors = [_Worker.remote(ref) for _ in range(workers)]  # type: ignore[attr-defined]

        def pipeline(
            batches: Sequence[Sequence[Candidate]],
        ) -> Iterator[tuple[list[Evaluation], float]]:
            shared = [split(cands, len(actors)) for cands in batches]
            sent = [
                [a.run.remote(c) for a, c in zip(actors, parts, strict=False)]
                for parts, _ in shared
            ]
            for (_, back), futures in zip(shared, sent, strict=True):
                yield _gather(ray.get(futures), back) if futures else ([], 0.0)

        def run(cands: Sequence[Candidate]) -> tuple[list[Evaluation], float]:
            (out,) = pipeline([cands])
            return out

        yield Run(run, pipeline)
    finally:
        if started:
            ray.shutdown()
