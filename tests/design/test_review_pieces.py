"""Review check of the local pool's sharing (parallel._scheduled): this process is one of
the workers, so a batch of one piece is evaluated here, not sent to a pool worker while
this process waits for it."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from modrobot.design import parallel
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
