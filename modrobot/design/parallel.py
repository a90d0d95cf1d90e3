"""Evaluating candidates in parallel: in this process, a process pool, or Ray actors.

:func:`runner` returns a context manager that yields ``run(candidates) -> evaluations``
(in the candidates' order, whatever finishes first). Each worker holds its own copy of
the evaluator (picklable, with its caches), so a candidate's evaluation does not depend
on which worker made it: a search gives the same result for any number of workers.

``backend="ray"`` starts Ray as training does
(:func:`modrobot.learning.rollout.ray_backend.connect`: a local instance, or the cluster
at ``address``) and shuts it down after the search when it started it.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from ..errors import DesignError

if TYPE_CHECKING:
    from .candidate import Candidate
    from .evaluate import Evaluation

Run = Callable[[Sequence["Candidate"]], list["Evaluation"]]
"""Evaluates candidates, returning their evaluations in order."""

_WORKER: dict[str, Any] = {}
"""The evaluator of a pool worker process (set by its initializer)."""


def _init(evaluator: Any) -> None:
    _WORKER["evaluator"] = evaluator


def _evaluate_chunk(candidates: Sequence[Candidate]) -> list[Evaluation]:
    evaluator = _WORKER["evaluator"]
    return [evaluator(c) for c in candidates]


def _chunks(items: Sequence[Any], n: int) -> list[Sequence[Any]]:
    """``items`` in ``n`` contiguous chunks (sizes differing by at most one; none empty)."""
    n = max(1, min(n, len(items)))
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for k in range(n):
        end = start + size + (k < extra)
        out.append(items[start:end])
        start = end
    return out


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
    if backend == "local" and workers <= 1:
        yield lambda cands: [evaluator(c) for c in cands]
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
    context = multiprocessing.get_context("spawn")  # no fork of a process with threads
    pool = ProcessPoolExecutor(
        workers, mp_context=context, initializer=_init, initargs=(evaluator,)
    )
    try:

        def run(cands: Sequence[Candidate]) -> list[Evaluation]:
            if len(cands) < 2:
                return [evaluator(c) for c in cands]
            out: list[Evaluation] = []
            try:
                for part in pool.map(_evaluate_chunk, _chunks(list(cands), workers)):
                    out.extend(part)
            except BrokenProcessPool:
                raise DesignError(
                    "--workers: a worker process died (killed, or out of memory); run again, "
                    "or with fewer workers"
                ) from None
            return out

        yield run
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
            self.evaluator = evaluator

        def run(self, cands: Sequence[Candidate]) -> list[Evaluation]:
            return [self.evaluator(c) for c in cands]

    try:
        ref = ray.put(evaluator)
        actors = [_Worker.remote(ref) for _ in range(workers)]  # type: ignore[attr-defined]

        def run(cands: Sequence[Candidate]) -> list[Evaluation]:
            chunks = _chunks(list(cands), len(actors))
            futures = [a.run.remote(c) for a, c in zip(actors, chunks, strict=False) if c]
            out: list[Evaluation] = []
            for part in ray.get(futures):
                out.extend(part)
            return out

        yield run
    finally:
        if started:
            ray.shutdown()
