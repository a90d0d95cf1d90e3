"""Design search: the assembly of the modules you own that does a job best.

The public API::

    from modrobot.design import load_task, search, write_report

    task = load_task("examples/design/planar_reach.yaml")
    result = search(task, budget=2000, seed=0)
    print(result.summary())        # the best design, or the tightest constraint
    write_report(result, "design/planar_reach")   # specs, IK, report, pictures

A task (:mod:`.task`) lists the inventory, the goals, obstacles, constraints and the
objective; :mod:`.space` enumerates the chains the inventory builds, :mod:`.evaluate`
scores one, :mod:`.search` finds the best (exactly for small spaces), :mod:`.parallel`
spreads evaluations over processes or Ray, :mod:`.report` writes the results.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_names
from .candidate import Candidate, Part
from .search import SearchResult, search
from .space import Space
from .task import Choice, DesignTask, Range, load_task, parse_task

if TYPE_CHECKING:
    from .evaluate import Evaluation, Evaluator, evaluate
    from .report import write_report

_LAZY = {
    "Evaluation": ".evaluate",
    "Evaluator": ".evaluate",
    "evaluate": ".evaluate",
    "write_report": ".report",
}
"""Names imported on first use (Pinocchio and MuJoCo load with them)."""


__getattr__ = lazy_names(__name__, _LAZY, globals())


__all__ = [
    "Candidate",
    "Choice",
    "DesignTask",
    "Evaluation",
    "Evaluator",
    "Part",
    "Range",
    "SearchResult",
    "Space",
    "evaluate",
    "load_task",
    "parse_task",
    "search",
    "write_report",
]
