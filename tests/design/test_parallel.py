"""Parallel evaluation: batches to the workers, results in order, the cost counted."""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Any

import pytest

from modrobot.design import parallel, search
from modrobot.design.candidate import Candidate
from modrobot.design.evaluate import Evaluation, Evaluator
from modrobot.design.parallel import MIN_SHARE, pieces, runner, split
from modrobot.design.task import parse_task
from tests.design.test_search import SMALL

search_module = importlib.import_module("modrobot.design.search")


def _arms() -> list[Candidate]:
    return [
        Candidate.of(
            [
                "fixed_base",
                ("revolute", {"axis": axis}),
                ("link", {"length": length}),
                "tool_flange",
            ]
        )
        for axis in ([0, 0, 1], [0, 1, 0])
        for length in (0.1, 0.2, 0.3)
    ] + [Candidate.of(["fixed_base", "revolute", "revolute", "tool_flange"])]


@pytest.mark.parametrize("n", [1, 2, 3, 7, 20])
def test_split_shares_every_candidate_once_and_gives_the_order_back(n: int) -> None:
    """The shares hold every candidate once, each sorted by module sequence; a sequence
    of fewer than ``n * MIN_SHARE`` candidates is whole in one share, a larger one dealt
    (its counts at most one apart); ``back`` puts the shares' concatenation in the
    candidates' order."""
    cands = _arms()
    mixed = [cands[6], *cands[:3], cands[6], *cands[3:6]]
    many = [cands[i % 6] for i in range(n * MIN_SHARE)]  # one sequence, dealt
    batch = [*mixed, *many]
    shares, back = split(batch, n)
    assert 1 <= len(shares) <= n and all(shares)
    for share in shares:
        assert [c.modules for c in share] == sorted(c.modules for c in share)
    for modules in {c.modules for c in batch}:
        counts = [sum(c.modules == modules for c in share) for share in shares]
        total = sum(c.modules == modules for c in batch)
        if total >= n * MIN_SHARE:
            assert len(shares) == n and max(counts) - min(counts) <= 1
        else:
            assert sorted(counts)[-1] == total  # whole in one share
    flat = [c for share in shares for c in share]
    assert [flat[at] for at in back] == batch


def test_split_sends_small_sequences_whole_to_the_cheapest_share() -> None:
    """Small sequences go whole to the share that costs least so far, largest first: two
    workers and sequences of 5, 4 and 3 candidates give shares of 5 and 4 + 3."""
    a = Candidate.of(["fixed_base", "revolute", "tool_flange"])
    b = Candidate.of(["fixed_base", "revolute", "revolute", "tool_flange"])
    c = Candidate.of(["fixed_base", "revolute", "revolute", "revolute", "tool_flange"])
    shares, _ = split([a] * 5 + [b] * 4 + [c] * 3, 2)
    assert sorted(len(s) for s in shares) == [5, 7]
    single, back = split([a] * 5, 2)
    assert len(single) == 1 and back == list(range(5))


@pytest.mark.parametrize("n", [1, 2, 4])
def test_pieces_hold_every_candidate_once_in_sequence_order(n: int) -> None:
    """Pieces of work hold every index once, in module-sequence order, each piece of one
    sequence and in its order, none larger than PIECE."""
    cands = _arms()
    big = [cands[i % 6] for i in range(2 * parallel.PIECE + 3)]
    batch = [cands[6], *cands[:3], *big, cands[6], *cands[3:6]]
    out = pieces(batch, n)
    flat = [i for piece in out for i in piece]
    assert sorted(flat) == list(range(len(batch)))
    order = [batch[i].modules for i in flat]
    assert order == sorted(order)
    for piece in out:
        assert 0 < len(piece) <= parallel.PIECE and piece == sorted(piece)
        assert len({batch[i].modules for i in piece}) == 1


def test_pieces_cut_a_sequence_only_where_it_shortens_the_batch() -> None:
    """Two workers: sequences of 30 and 20 candidates stay whole (cutting would add a
    fixed part without shortening the batch); one sequence of 100 is halved; one worker
    gets whole sequences."""
    a = Candidate.of(["fixed_base", "revolute", "tool_flange"])
    b = Candidate.of(["fixed_base", "revolute", "revolute", "tool_flange"])
    assert sorted(len(p) for p in pieces([a] * 30 + [b] * 20, 2)) == [20, 30]
    assert sorted(len(p) for p in pieces([a] * 100, 2)) == [50, 50]
    assert sorted(len(p) for p in pieces([a] * 100 + [b] * 20, 1)) == [20, 100]
    assert sorted(len(p) for p in pieces([a] * 5, 2)) == [5]


@pytest.mark.parametrize("method", ["enumerate", "beam", "random"])
def test_streamed_pieces_on_two_workers_give_one_workers_search(
    method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With small batches streamed ahead and pieces of two or three candidates (many
    pieces per batch, handed out as the two processes free), two workers give the
    designs, numbers and evaluation count of one."""
    task = parse_task(SMALL)
    one = search(task, method=method, budget=90, seed=4)
    monkeypatch.setattr(search_module, "BATCH", 6)
    monkeypatch.setattr(parallel, "MIN_SHARE", 2)
    monkeypatch.setattr(parallel, "PIECE", 3)
    two = search(task, method=method, budget=90, seed=4, workers=2)
    assert two.batches > 3
    assert [e.candidate for e in two.best] == [e.candidate for e in one.best]
    assert [e.objective for e in two.best] == [e.objective for e in one.best]
    assert [dict(e.margins) for e in two.best] == [dict(e.margins) for e in one.best]
    assert two.evaluations == one.evaluations and two.found_at == one.found_at


class _Counting(Evaluator):
    """An evaluator that records the size of every ``many`` call."""

    sizes: list[int]

    def many(self, candidates: Sequence[Candidate]) -> list[Evaluation]:
        self.sizes.append(len(candidates))
        return super().many(candidates)


def test_one_worker_evaluates_each_batch_in_one_call() -> None:
    """Without worker processes, a batch is one call of ``many``; the run counts its
    calls, evaluations and time."""
    task = parse_task(SMALL)
    evaluator = _Counting(task)
    evaluator.sizes = []
    cands = _arms()
    with runner(evaluator) as run:
        evs = run(cands)
        run(cands[:2])
    assert evaluator.sizes == [len(cands), 2]
    assert [e.candidate for e in evs] == cands
    assert run.calls == 2 and run.evaluations == len(cands) + 2
    assert run.seconds > 0 and run.cpu > 0


def test_two_workers_give_what_one_gives_in_order() -> None:
    """Two worker processes, each with its share of a batch, return the evaluations of
    one process, in the candidates' order; their CPU time is counted."""
    task = parse_task(SMALL)
    cands = _arms()
    mixed = [cands[6], *cands[:3], cands[6], *cands[3:6]]
    with runner(Evaluator(task)) as run:
        one = run(mixed)
    with runner(Evaluator(task), workers=2) as run:
        two = run(mixed)
        assert run.cpu > 0
    assert [e.candidate for e in two] == mixed
    assert [e.objective for e in two] == [e.objective for e in one]
    assert [dict(e.margins) for e in two] == [dict(e.margins) for e in one]


def test_the_batch_size_does_not_change_a_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """A search in batches of 5 returns what it returns in batches of BATCH (the same
    designs, numbers and evaluations), and says what its evaluation cost."""
    task = parse_task(SMALL)
    wide = search(task, method="beam", budget=100, seed=2)
    monkeypatch.setattr(search_module, "BATCH", 5)
    narrow = search(task, method="beam", budget=100, seed=2)
    assert [e.candidate for e in narrow.best] == [e.candidate for e in wide.best]
    assert [e.objective for e in narrow.best] == [e.objective for e in wide.best]
    assert narrow.evaluations == wide.evaluations
    assert narrow.batches > wide.batches > 0
    assert wide.evaluating > 0 and wide.evaluating_cpu > 0 and wide.rate > 0


def test_pieces_group_what_the_evaluator_batches_together() -> None:
    """With the evaluator's ``batch_key`` (the topology), module sequences that share
    one go in one piece (one IK batch, one fixed part), in module-sequence order; a
    sequence of another topology gets its own piece."""
    evaluator = Evaluator(parse_task(SMALL))
    a = Candidate.of(["fixed_base", "revolute", "link", "tool_flange"])
    b = Candidate.of(["fixed_base", "link", "revolute", "tool_flange"])
    c = Candidate.of(["fixed_base", "revolute", "revolute", "tool_flange"])
    assert evaluator.batch_key(a) == evaluator.batch_key(b) != evaluator.batch_key(c)
    batch = [b, a, c, b, a]
    assert len(pieces(batch, 2)) == 3  # one per module sequence
    out = pieces(batch, 2, evaluator.batch_key)
    assert sorted(map(sorted, out)) == [[0, 1, 3, 4], [2]]
    together = next(p for p in out if len(p) == 4)
    assert [batch[i].modules for i in together] == sorted(batch[i].modules for i in together)


MIXED: dict[str, Any] = {
    "name": "mixed",
    "inventory": [
        "fixed_base",
        {"module": "revolute", "count": 2, "params": {"axis": {"choice": [[0, 0, 1], [1, 0, 0]]}}},
        "bare_revolute",
        "bare_continuous",
        {"module": "adapter", "params": {"radius": {"choice": [0.0, 0.03]}, "xyz": [0.2, 0, 0]}},
        {"module": "link", "params": {"length": {"range": [0.1, 0.3]}}},
        "tool_flange",
    ],
    "goals": [[0.25, 0.1, 0.3], {"position": [0.1, -0.2, 0.3], "rpy": [3.14159, 0, 0]}],
    "obstacles": [{"shape": "sphere", "size": 0.03, "position": [0.1, 0.0, 0.2]}],
    "constraints": {"max_dof": 3, "collisions": True, "torque_margin": 1.2},
}


def test_an_evaluation_does_not_depend_on_its_batch_or_what_came_before() -> None:
    """Candidates whose module sequences share topologies (revolute, bare revolute and
    continuous joints of other limits; adapters with and without a tube), each
    evaluated in a fresh evaluator, equal their evaluations in batches cut at random, in
    shuffled orders, in an evaluator that has seen the others."""
    import random

    from modrobot.design.space import Space

    task = parse_task(MIXED)
    rng = random.Random(5)
    cands = rng.sample(list(Space(task).candidates(prune=False)), 40)
    alone = {c: Evaluator(task)(c) for c in cands}
    seen = Evaluator(task)
    for _ in range(2):
        order = cands[:]
        rng.shuffle(order)
        at = 0
        while at < len(order):
            size = rng.randint(1, 12)
            for ev in seen.many(order[at : at + size]):
                own = alone[ev.candidate]
                assert ev.objective == own.objective and ev.feasible == own.feasible
                assert dict(ev.margins) == dict(own.margins), ev.candidate
                assert ev.closest == own.closest
            at += size
