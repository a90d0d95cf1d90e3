"""Evaluations: margins, objective, determinism, batches equal to one by one, workers."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from modrobot.design.batch_ik import rotation_error
from modrobot.design.candidate import Candidate
from modrobot.design.evaluate import (
    PENALTY,
    Evaluator,
    benchmark_case,
    evaluate,
    full_build_rate,
    measure_rate,
)
from modrobot.design.fastkin import FastChain
from modrobot.design.task import parse_task, rpy_matrix
from tests.design.test_constraints import ARM, GOAL, INVENTORY


def _same(a: object, b: object) -> None:
    ea, eb = a, b
    assert ea.feasible == eb.feasible and ea.tightest == eb.tightest  # type: ignore[attr-defined]
    assert ea.margins == pytest.approx(eb.margins)  # type: ignore[attr-defined]
    assert ea.objective == pytest.approx(eb.objective)  # type: ignore[attr-defined]


def test_an_evaluation_carries_every_goal_and_margin() -> None:
    """Per goal: the IK solution, its errors, manipulability and torque ratio; the
    objective is the weighted sum; to_json is plain data."""
    task = parse_task(
        {
            "inventory": INVENTORY,
            "goals": [GOAL, [0.3, -0.2, 0.3]],
            "objective": {"mass": 1.0, "modules": 0.5, "dof": 0.25, "manipulability": 2.0},
        }
    )
    ev = evaluate(task, ARM)
    assert ev.feasible and ev.dof == 3 and len(ev.q) == 2
    assert all(e < 1e-3 for e in ev.errors)
    assert all(m > 0 for m in ev.manipulability) and all(0 < t < 1 for t in ev.torque)
    chain = FastChain.of(ARM)
    expected = chain.mass + 0.5 * 7 + 0.25 * 3 - 2.0 * min(ev.manipulability)
    assert ev.objective == pytest.approx(expected) and ev.raw_objective == ev.objective
    assert ev.tightest == min(ev.margins, key=lambda k: ev.margins[k])
    data = json.loads(json.dumps(ev.to_json()))
    assert data["feasible"] and len(data["goals"]) == 2 and data["goals"][0]["q"]


def test_infeasible_designs_rank_after_feasible_ones() -> None:
    """An infeasible design's objective adds the penalty, so it ranks after every
    feasible one, closer misses first."""
    near = parse_task({"inventory": INVENTORY, "goals": [[0.75, 0.0, 0.3]]})
    far = parse_task({"inventory": INVENTORY, "goals": [[1.5, 0.0, 0.3]]})
    a, b = evaluate(near, ARM), evaluate(far, ARM)
    assert not a.feasible and not b.feasible
    assert PENALTY < a.objective < b.objective


def test_evaluations_are_deterministic_and_batches_equal_one_by_one() -> None:
    """The same seed gives the same evaluation; Evaluator.many gives what one-by-one
    calls give, whatever the mix of module sequences."""
    task, cands = benchmark_case(3, candidates=12, seed=3)
    mixed = [*cands, ARM, *cands[:3]]
    one = Evaluator(task, seed=5)
    batch = Evaluator(task, seed=5).many(mixed)
    for c, ev in zip(mixed, batch, strict=True):
        _same(one(c), ev)
        assert ev.candidate == c
    again = Evaluator(task, seed=5)(cands[0])
    _same(again, batch[0])


def test_the_evaluator_pickles_for_workers() -> None:
    """A pickled evaluator (as sent to a worker process) evaluates the same."""
    task = parse_task({"inventory": INVENTORY, "goals": [GOAL]})
    ev = Evaluator(task, seed=2)
    copy = pickle.loads(pickle.dumps(ev))
    _same(copy(ARM), ev(ARM))


def test_orientation_goals_are_met_within_their_angle() -> None:
    """A goal with an orientation is reached within its angle tolerance (checked on the
    full build), and missed when the arm cannot turn the tool that way."""
    wrist = Candidate.of(
        [
            *ARM.parts[:-1],
            ("revolute", {"axis": [0, 1, 0]}),
            ("revolute", {"axis": [0, 0, 1]}),
            "tool_flange",
        ]
    )
    chain = FastChain.of(wrist)
    q = np.array([0.4, 0.5, 0.9, -0.6, 0.3])
    pose = chain.fk(q)
    rpy = _rpy(pose[:3, :3])
    goal = {"position": pose[:3, 3].tolist(), "rpy": rpy, "angle_tolerance": 0.01}
    inventory = [
        "fixed_base",
        {"module": "revolute", "count": 5},
        {"module": "link", "count": 2},
        "tool_flange",
    ]
    task = parse_task({"inventory": inventory, "goals": [goal]})
    ev = evaluate(task, wrist)
    assert ev.feasible, ev.margins
    full = wrist.assembly("check").kinematics().fk(ev.q[0])
    assert np.linalg.norm(full[:3, 3] - pose[:3, 3]) < 1e-3
    angle = np.linalg.norm(rotation_error(pose[None, :3, :3], full[None, :3, :3]))
    assert angle < 0.01
    flipped = {**goal, "rpy": [rpy[0] + 2.0, rpy[1], rpy[2]]}
    ev = evaluate(parse_task({"inventory": inventory, "goals": [flipped]}), ARM)  # 3 DoF
    assert not ev.feasible and ev.tightest == "reach[0]"


def _rpy(rot: np.ndarray) -> list[float]:
    pitch = float(np.arcsin(-rot[2, 0]))
    roll = float(np.arctan2(rot[2, 1], rot[2, 2]))
    yaw = float(np.arctan2(rot[1, 0], rot[0, 0]))
    assert np.allclose(rpy_matrix([roll, pitch, yaw]), rot)
    return [roll, pitch, yaw]


def test_rotation_error_is_the_rotation_vector() -> None:
    """log(R_goal R^T) of known rotations, the half turn included."""
    for angle in (0.0, 0.3, 2.0, np.pi):
        axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
        err = rotation_error(rot[None], np.eye(3)[None])[0]
        assert np.linalg.norm(err) == pytest.approx(angle, abs=1e-9)
        if 0 < angle < np.pi:
            assert np.allclose(err, angle * axis)


def test_an_ordered_path_is_solved_goal_after_goal() -> None:
    """Goals given as a path are all reached, each IK starting from the previous one."""
    points = [[0.35, 0.1 * k, 0.35] for k in range(-2, 3)]
    ordered = parse_task({"inventory": INVENTORY, "goals": points, "ordered": True})
    ev = evaluate(ordered, ARM)
    assert ev.feasible and all(q is not None for q in ev.q)
    steps = [np.abs(b - a).max() for a, b in zip(ev.q[:-1], ev.q[1:], strict=True)]
    assert max(steps) < 1.0  # neighbouring goals, neighbouring solutions


def test_measure_rate_reports_rates() -> None:
    """measure_rate returns counts and rates for one process and in batches."""
    task, cands = benchmark_case(2, candidates=8)
    one = measure_rate(task, cands)
    batched = measure_rate(task, cands, batch=4)
    for r in (one, batched):
        assert r["evaluations"] == 8 and r["per_second"] > 0 and r["per_cpu_second"] > 0
    assert one["feasible"] == batched["feasible"]
    base = full_build_rate(cands, limit=2)
    assert base["models"] == 2 and base["per_cpu_second"] > 0


def test_measure_rate_on_two_worker_processes() -> None:
    """Two worker processes evaluate every candidate."""
    task, cands = benchmark_case(2, candidates=16)
    r = measure_rate(task, cands, workers=2, batch=4)
    assert r["evaluations"] == 16 and r["per_second"] > 0


def test_reachable_goals_are_reached_on_random_chains() -> None:
    """Goals placed by the chains themselves (forward kinematics of random configurations
    within the limits) are reached: at least 97 % over random generic and HEBI chains,
    whose bare joints, prismatic rails and offsets make local minima."""
    from modrobot.design import batch_ik
    from modrobot.design.evaluate import goal_set
    from modrobot.modules.catalog import Catalog
    from tests.design.chains import random_chain

    rng = np.random.default_rng(0)
    total = reached = 0
    for family in ("generic", "hebi"):
        for _ in range(25):
            chain = FastChain.of(random_chain(rng, family, Catalog.default()))
            lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
            hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
            points = [chain.fk(q)[:3, 3].tolist() for q in rng.uniform(lo, hi, (3, chain.dof))]
            task = parse_task({"inventory": ["fixed_base", "tool_flange"], "goals": points})
            sol = batch_ik.solve(chain, goal_set(task), seed=1)
            total += len(points)
            reached += int(sol.reached.sum())
    assert reached >= 0.97 * total, f"{reached} of {total}"


def test_ik_results_do_not_depend_on_the_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    """A candidate's solutions are the same alone and in a batch, retries included."""
    from modrobot.design import batch_ik
    from modrobot.design.evaluate import goal_set
    from modrobot.modules.catalog import Catalog
    from tests.design.chains import random_chain

    descents = []
    real = batch_ik._descend

    def counted(*args: object, **kwargs: object) -> object:
        descents.append(1)
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(batch_ik, "_descend", counted)
    rng = np.random.default_rng(0)
    retried = 0
    for _ in range(40):
        chain = FastChain.of(random_chain(rng, "generic", Catalog.default()))
        lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
        hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
        points = [chain.fk(q)[:3, 3].tolist() for q in rng.uniform(lo, hi, (3, chain.dof))]
        goals = goal_set(parse_task({"inventory": ["fixed_base", "tool_flange"], "goals": points}))
        descents.clear()
        alone = batch_ik.solve(chain, goals, seed=4)
        retried += len(descents) > 1
        batch = batch_ik.solve_many([chain, chain, chain], goals, seed=4)
        for sol in batch:
            assert np.array_equal(sol.q, alone.q) and np.array_equal(sol.error, alone.error)
    assert retried > 0  # the retries were exercised


def test_a_chain_without_joints_is_evaluated() -> None:
    """A chain of a base, a tube and a tool (no joint) is evaluated, not a crash: it
    reaches the one point its tool is at, within every other constraint, and misses any
    other point by the distance; a batch gives what one by one gives."""
    rigid = Candidate.of(
        [("fixed_base", {"height": 0.1}), ("link", {"length": 0.2}), "tool_flange"]
    )
    chain = FastChain.of(rigid)
    assert chain.dof == 0
    tip = chain.fk(np.zeros(0))[:3, 3]
    data = {
        "inventory": [{"module": "fixed_base", "params": {"height": 0.1}}, "link", "tool_flange"],
        "obstacles": [{"shape": "sphere", "size": 0.05, "position": [0.4, 0.4, 0.4]}],
        "constraints": {"collisions": True, "torque_margin": 1.5},
        "objective": {"mass": 1.0, "manipulability": 1.0, "torque": 1.0},
    }
    at = evaluate(parse_task({**data, "goals": [tip.tolist(), tip.tolist()]}), rigid)
    assert at.feasible and at.dof == 0 and all(q is not None and q.shape == (0,) for q in at.q)
    assert at.manipulability == (0.0, 0.0) and at.torque == (0.0, 0.0)
    assert {"collision[1]", "torque[1]", "limits[1]"} <= set(at.margins)
    away = (tip + np.array([0.0, 0.0, 0.01])).tolist()
    miss = Evaluator(parse_task({**data, "goals": [tip.tolist(), away]}))
    ev = miss(rigid)
    assert not ev.feasible and ev.tightest == "reach[1]" and ev.q[1] is None
    assert ev.errors[1] == pytest.approx(0.01)
    for other in miss.many([rigid, ARM, rigid]):
        if other.candidate == rigid:
            _same(other, ev)


def test_rows_creeping_towards_a_miss_stop_early(monkeypatch: pytest.MonkeyPatch) -> None:
    """Goals just beyond reach: the rows that creep towards the closest point stop after
    a window without :data:`~modrobot.design.batch_ik.SLOW` progress, with fewer steps
    in all (rows times iterations) than without the window, the same goals reached and
    misses within 2 % of what the descent without the window finds."""
    from modrobot.design import batch_ik
    from modrobot.design.evaluate import goal_set
    from modrobot.modules.catalog import Catalog
    from tests.design.chains import random_chain

    calls: list[int] = []  # the steps the rows took

    def counted(*args: object) -> object:
        q, err, ang, steps = batch_ik._run(*args)  # type: ignore[arg-type]
        calls.append(int(steps.sum()))
        return q, err, ang

    monkeypatch.setattr(batch_ik, "_descend", counted)
    # the window alone: the cap on iterations (which ends every creeping row too) lifted
    monkeypatch.setattr(batch_ik, "MAX_ITERATIONS", 60)
    rng = np.random.default_rng(3)
    window = batch_ik.SLOW  # read once: the loop below sets it
    iterations = {"window": 0, "none": 0}
    missed = 0
    for family in ("generic", "hebi") * 10:
        chain = FastChain.of(random_chain(rng, family, Catalog.default()))
        lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -np.pi)
        hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], np.pi)
        points = [chain.fk(q)[:3, 3] for q in rng.uniform(lo, hi, (3, chain.dof))]
        far = [(p * (1.0 + 0.3 * rng.random())).tolist() for p in points]  # most beyond
        goals = goal_set(parse_task({"inventory": ["fixed_base", "tool_flange"], "goals": far}))
        sols = {}
        for name, slow in (("window", window), ("none", 0.0)):
            monkeypatch.setattr(batch_ik, "SLOW", slow)
            calls.clear()
            sols[name] = batch_ik.solve(chain, goals, seed=2)
            iterations[name] += sum(calls)
        a, b = sols["window"], sols["none"]
        assert np.array_equal(a.reached, b.reached)
        miss = ~b.reached
        missed += int(miss.sum())
        assert np.all(a.error[miss] <= 1.02 * b.error[miss] + 1e-5)
    assert missed > 10
    assert iterations["window"] < 0.95 * iterations["none"], iterations


def test_candidates_whose_parameters_change_their_shapes_batch_together() -> None:
    """An adapter's tube (radius > 0) collides where a bare adapter (radius 0: no shape)
    does not: evaluated in one batch, each candidate's collisions are its own."""
    inventory = ["fixed_base", "revolute", "adapter", "tool_flange"]

    def arm(radius: float) -> Candidate:
        return Candidate.of(
            [
                "fixed_base",
                "revolute",
                ("adapter", {"radius": radius, "xyz": [0.3, 0.0, 0.0]}),
                "tool_flange",
            ]
        )

    task = parse_task(
        {
            "inventory": inventory,
            "goals": [[0.3, 0.0, 0.25]],  # the tool at q = 0; the tube through the obstacle
            "obstacles": [{"shape": "sphere", "size": 0.01, "position": [0.15, 0.0, 0.2]}],
            "constraints": {"collisions": True},
        }
    )
    alone = [Evaluator(task)(arm(r)) for r in (0.0, 0.03)]
    for batch in ([arm(0.0), arm(0.03)], [arm(0.03), arm(0.0)]):
        for ev in Evaluator(task).many(batch):
            _same(ev, alone[0 if ev.candidate == arm(0.0) else 1])
    assert alone[0].feasible and not alone[1].feasible
    assert alone[1].closest == ("adapter1_in / obstacles[0]",)


def test_a_candidate_is_evaluated_the_same_batched_with_one_of_other_joint_limits() -> None:
    """A revolute joint (limits +-3.1416) and a bare one (+-12.5664) give chains of one
    topology: batched together, each is solved within its own limits (the IK projects and
    seeds a batch by one chain's), as it is alone."""

    def arm(joint: str) -> Candidate:
        wrist = ("revolute", {"axis": [1.0, 0.0, 0.0]})
        return Candidate.of(["fixed_base", joint, ("link", {"length": 0.3}), wrist, "tool_flange"])

    short, long = arm("bare_revolute"), arm("revolute")
    chain = FastChain.of(short)
    goals = [chain.fk(q)[:3, 3].tolist() for q in ([2.5, 1.0], [-2.8, -0.5])]
    inventory = [
        "fixed_base",
        {"module": "revolute", "count": 2},
        "bare_revolute",
        "link",
        "tool_flange",
    ]
    task = parse_task({"inventory": inventory, "goals": goals})
    alone = {c: Evaluator(task)(c) for c in (short, long)}
    for batch in ([short, long], [long, short]):
        for ev in Evaluator(task).many(batch):
            _same(ev, alone[ev.candidate])
            for q, own in zip(ev.q, alone[ev.candidate].q, strict=True):
                assert (q is None) == (own is None)
                assert q is None or np.array_equal(q, own)
