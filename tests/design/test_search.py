"""Design search: the optimum found, exactly or heuristically, reproducibly."""

from __future__ import annotations

from typing import Any

import pytest

from modrobot.design import search
from modrobot.design.candidate import Candidate, Part
from modrobot.design.search import rank
from modrobot.design.space import Space
from modrobot.design.task import parse_task
from modrobot.errors import DesignError

# One revolute module about y at height 0.16 m (pedestal 0.1 + joint offset 0.06); its
# output flange 0.04 m from the axis, then a tube, then a 0.05 m tool: turned a quarter
# turn, the tool tip is 0.04 + L + 0.05 m in front of the axis. The goal 0.39 m in front
# is reached with L = 0.3 m only (one tube of 0.3, or 0.1 + 0.2: the same mass, one module
# more); a tube before the joint puts the axis too high to reach it.
KNOWN: dict[str, Any] = {
    "name": "known",
    "inventory": [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "params": {"axis": [0, 1, 0]}},
        {"module": "link", "count": 2, "params": {"length": {"choice": [0.1, 0.2, 0.3, 0.4]}}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ],
    "goals": [{"position": [0.39, 0.0, 0.16], "tolerance": 0.002}],
    "constraints": {"collisions": False, "torque_margin": None},
    "objective": {"mass": 1.0, "modules": 0.1},
}
OPTIMUM = Candidate.of(
    [
        ("fixed_base", {"height": 0.1}),
        ("revolute", {"axis": [0, 1, 0]}),
        ("link", {"length": 0.3}),
        ("tool_flange", {"length": 0.05}),
    ]
)

# Three joints, two tubes, two goals: a space of a few hundred candidates.
SMALL: dict[str, Any] = {
    "name": "small",
    "inventory": [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "count": 3, "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0]]}}},
        {"module": "link", "count": 2, "params": {"length": {"range": [0.1, 0.3], "step": 0.1}}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ],
    "goals": [[0.3, 0.1, 0.3], [0.2, -0.2, 0.25]],
    "constraints": {"max_dof": 3, "collisions": False},
    "objective": {"mass": 1.0, "modules": 0.05},
}


def test_the_known_optimum_is_found_by_enumeration() -> None:
    """A task whose optimum is known by construction: enumeration finds it, exactly."""
    result = search(parse_task(KNOWN))
    assert result.method == "enumerate" and result.exact
    assert result.feasible
    assert result.best[0].candidate == OPTIMUM
    assert result.evaluations <= Space(parse_task(KNOWN)).size()
    assert "reach[0]" in result.best[0].margins


def test_the_known_optimum_is_found_by_the_heuristic_search() -> None:
    """Beam search + CMA-ES finds the same optimum within a small budget."""
    result = search(parse_task(KNOWN), method="beam", budget=60)
    assert not result.exact and result.evaluations <= 60
    assert result.best[0].candidate == OPTIMUM


def test_found_at_counts_the_evaluations_until_the_best_was_first_matched() -> None:
    """``found_at``: the enumeration of a fixed budget finds its best no sooner and no
    later than the search with the budget cut right there."""
    task = parse_task(KNOWN)
    full = search(task, method="enumerate")
    assert 1 <= full.found_at <= full.evaluations
    cut = search(task, method="enumerate", budget=full.found_at)
    assert cut.best[0].objective == pytest.approx(full.best[0].objective, abs=1e-9)
    assert cut.found_at == full.found_at
    if full.found_at > 1:
        short = search(task, method="enumerate", budget=full.found_at - 1)
        assert short.best[0].objective > full.best[0].objective + 1e-9


def test_beam_search_finds_the_enumerations_optimum_on_a_small_task() -> None:
    """On a few hundred candidates, the heuristic's best equals the exhaustive one."""
    task = parse_task(SMALL)
    exact = search(task, method="enumerate")
    beam = search(task, method="beam", budget=exact.evaluations // 2)
    assert exact.exact and exact.feasible
    assert beam.best[0].objective == pytest.approx(exact.best[0].objective, abs=1e-9)


def test_ranked_feasible_first_then_by_objective() -> None:
    """The result's designs are in rank order, feasible ones before infeasible ones."""
    result = search(parse_task(SMALL), top=8)
    keys = [rank(ev) for ev in result.best]
    assert keys == sorted(keys) and len(result.best) == 8
    flags = [ev.feasible for ev in result.best]
    assert flags == sorted(flags, reverse=True)


@pytest.mark.parametrize("method", ["beam", "random"])
def test_same_seed_same_result(method: str) -> None:
    """The heuristic and the random search repeat themselves for a seed."""
    task = parse_task(SMALL)
    a = search(task, method=method, budget=80, seed=3)
    b = search(task, method=method, budget=80, seed=3)
    assert [e.candidate for e in a.best] == [e.candidate for e in b.best]
    assert a.evaluations == b.evaluations


def test_same_result_for_any_worker_count() -> None:
    """Two worker processes give the result one gives (same designs, same numbers)."""
    task = parse_task(SMALL)
    one = search(task, method="beam", budget=120, seed=1)
    two = search(task, method="beam", budget=120, seed=1, workers=2)
    assert [e.candidate for e in one.best] == [e.candidate for e in two.best]
    assert [e.objective for e in one.best] == [e.objective for e in two.best]
    assert one.evaluations == two.evaluations


def test_random_search_spends_its_budget() -> None:
    """The baseline evaluates the budget's number of distinct candidates."""
    result = search(parse_task(SMALL), method="random", budget=50)
    assert result.evaluations == 50 and result.method == "random"


def test_no_solution_names_the_tightest_constraint() -> None:
    """A goal beyond every chain: nothing feasible, and the reason is reach[0]."""
    task = parse_task({**SMALL, "goals": [[1.5, 0.0, 1.0]]})
    result = search(task)
    assert not result.feasible and result.exact
    assert result.tightest == "reach[0]"
    assert "no design in the inventory" in result.failure()
    assert "reach[0]" in result.failure()


def test_no_solution_by_mass_names_mass() -> None:
    """A mass bound nothing meets: the closest design's tightest constraint is mass."""
    task = parse_task({**KNOWN, "constraints": {**KNOWN["constraints"], "max_mass": 0.1}})
    result = search(task)
    assert not result.feasible
    assert result.tightest == "mass" and result.tightest_margin is not None
    assert result.tightest_margin < 0
    assert "mass" in result.summary()


def test_progress_reports_the_best_so_far() -> None:
    """The progress callback sees evaluations grow to the total and a best design."""
    seen: list[tuple[int, int, Any]] = []
    search(parse_task(SMALL), progress=lambda d, t, b: seen.append((d, t, b)))
    assert seen and seen[-1][0] == seen[-1][1]
    assert [d for d, _, _ in seen] == sorted(d for d, _, _ in seen)
    assert seen[-1][2] is not None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "genetic"}, "method: expected one of auto, enumerate, beam, random"),
        ({"backend": "slurm"}, "--backend: expected one of local, ray"),
        ({"budget": 0}, "--budget: expected at least 1"),
        ({"workers": 0}, "--workers: expected at least 1"),
    ],
)
def test_bad_arguments_are_design_errors(kwargs: dict[str, Any], match: str) -> None:
    """Bad search arguments say what was expected and what was given."""
    with pytest.raises(DesignError, match=match):
        search(parse_task(SMALL), **kwargs)


def test_a_task_file_path_is_read() -> None:
    """search() takes a task file's path as well as a task."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "design" / "out_of_reach.yaml"
    result = search(path)
    assert not result.feasible and result.tightest == "reach[0]"


def test_candidates_evaluated_are_parts_of_the_space() -> None:
    """Every design the heuristic returns is a candidate of the space."""
    task = parse_task(SMALL)
    every = {c.key() for c in Space(task).candidates(prune=False)}
    result = search(task, method="beam", budget=100, top=10)
    assert all(ev.candidate.key() in every for ev in result.best)
    assert all(isinstance(p, Part) for ev in result.best for p in ev.candidate.parts)


@pytest.mark.slow
def test_ray_backend_gives_the_local_result() -> None:
    """The same search on a local Ray instance (two actors) finds what one process finds."""
    pytest.importorskip("ray")
    task = parse_task(SMALL)
    local = search(task, method="beam", budget=40, seed=2)
    remote = search(task, method="beam", budget=40, seed=2, backend="ray", workers=2)
    assert [e.candidate for e in remote.best] == [e.candidate for e in local.best]
    assert [e.objective for e in remote.best] == [e.objective for e in local.best]


def test_a_moved_base_moves_the_goals_with_it() -> None:
    """The known task with base and goal both shifted and turned: the same optimum."""
    task = parse_task(
        {
            **KNOWN,
            "base": {"position": [1.0, 2.0, 0.5], "rpy": [0.0, 0.0, 1.5707963267948966]},
            "goals": [{"position": [1.0, 2.39, 0.66], "tolerance": 0.002}],
        }
    )
    result = search(task)
    assert result.feasible and result.best[0].candidate == OPTIMUM


def test_cma_is_imported_without_plotting_and_statistics() -> None:
    """The heuristic's CMA-ES import leaves matplotlib and scipy.stats out (most of
    cma's import time), and importing them afterwards works as usual."""
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from modrobot.design.search import import_cma\n"
        "cma = import_cma()\n"
        "assert cma.CMAEvolutionStrategy is not None\n"
        "assert 'matplotlib' not in sys.modules and 'scipy.stats' not in sys.modules\n"
        "import scipy.stats, matplotlib\n"
        "assert sys.modules['scipy.stats'] is not None\n"
        "print('ok')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
