"""Review checks of the local pool's sharing: this process is one of the workers, so a
batch of one piece is evaluated here, not sent to a pool worker while this process waits
for it (parallel._scheduled); a batch of one or two large sequences is cut for every
worker (parallel.pieces)."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from modrobot.design import parallel
from modrobot.design.candidate import Candidate
from tests.design.test_parallel import _arms


class _Where:
    """An evaluator that records the thread of every call (a pool worker is a thread
    here: the scheduling is the same as with processes)."""

    def __init__(self) -> None:
        self.threads: list[str] = []

    def many(self, candidates: Sequence[Any]) -> list[Any]:
        self.threads += [threading.current_thread().name] * len(candidates)
        return list(candidates)


@pytest.mark.parametrize("batches", [1, 3])
def test_a_batch_of_one_piece_is_evaluated_in_this_process(
    batches: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Batches smaller than a piece, streamed or alone, with one pool worker: the first is
    this process's (its evaluator warm, nothing pickled), the next goes to the worker
    meanwhile; results in order."""
    cands = _arms()[:3]
    assert len(parallel.pieces(cands, 2)) == 1
    worker, here = _Where(), _Where()
    monkeypatch.setitem(parallel._WORKER, "evaluator", worker)
    with ThreadPoolExecutor(1, thread_name_prefix="pool") as pool:
        out = list(parallel._scheduled(pool, 1, here, [cands] * batches, 2))
    assert [evs for evs, _ in out] == [cands] * batches
    assert here.threads[: len(cands)] == [threading.main_thread().name] * len(cands)
    if batches > 1:
        assert worker.threads  # the pool worker took a later batch meanwhile


@pytest.mark.parametrize(
    ("sizes", "n", "expected"),
    [
        ((128,), 4, [32, 32, 32, 32]),  # one sequence on four workers: a quarter each
        ((100, 100), 4, [50, 50, 50, 50]),
        ((60, 60), 4, [30, 30, 30, 30]),
        ((64, 64), 3, [64, 64]),  # halving both would not shorten the batch
        ((64, 64, 64), 2, [32, 32, 64, 64]),
        ((100,), 2, [50, 50]),
    ],
)
def test_pieces_go_past_a_halving_that_only_ties(
    sizes: tuple[int, ...], n: int, expected: list[int]
) -> None:
    """Halving one of two equal largest pieces leaves the makespan as it was; halving the
    other then shortens it: the cut goes on through such ties (and keeps the best cut
    seen), so that every worker gets a share of one or two large sequences."""
    seqs = [
        Candidate.of(["fixed_base", *["revolute"] * (k + 1), "tool_flange"])
        for k in range(len(sizes))
    ]
    cands = [c for c, size in zip(seqs, sizes, strict=True) for _ in range(size)]
    out = parallel.pieces(cands, n)
    assert sorted(len(p) for p in out) == expected
    assert sorted(i for p in out for i in p) == list(range(len(cands)))
