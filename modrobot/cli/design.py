"""The ``design`` subcommand of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`): the best assembly of an inventory for a task.

Keep imports of heavy libraries inside the handler: every command imports this file.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from . import command, new_console


def register(sub: Any) -> None:
    """Add ``design`` to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser(
        "design",
        help="find the assembly of your modules that does a task best",
        description="Search the chains the task's inventory builds for the best design: "
        "exhaustively (exact) when the space is small, else beam search, local search and "
        "CMA-ES within the budget. Writes the best designs as specs, their IK solutions, "
        "report.md / report.json with every constraint's margin, and pictures of the best "
        "design at "
        "each goal. When no design is feasible the report is written and the command fails "
        "(exit status 2) naming the tightest constraint.",
    )
    p.add_argument("task", help="design task (YAML), e.g. examples/design/planar_reach.yaml")
    p.add_argument("-o", "--out", metavar="DIR", help="output folder (default design/<task name>)")
    p.add_argument(
        "--budget",
        type=int,
        metavar="N",
        help="most candidates evaluated (default: the whole space when it is small, else 2000)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--workers", type=int, default=1, metavar="N", help="parallel evaluators (default 1)"
    )
    p.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="where the evaluators run: local processes, or Ray (default local)",
    )
    p.add_argument("--address", help="Ray cluster address (with --backend ray; default: local)")
    p.add_argument(
        "--method",
        choices=["auto", "enumerate", "beam", "random"],
        default="auto",
        help="auto (default): enumerate small spaces, else beam (beam, local search, "
        "CMA-ES); random: the baseline",
    )
    p.add_argument("--top", type=int, default=5, metavar="N", help="designs written (default 5)")
    p.add_argument("--no-pictures", action="store_true", help="do not render pictures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _warm(quiet: bool) -> None:
    """The search's compiled kernels loaded before it starts; when that takes more than
    two seconds (compiled: the first search after install), say so on stderr."""
    from .._progress import note_if_slow
    from ..design.evaluate import warm

    note = (
        "compiling the search's kernels (the first search after install, about 25 s; "
        "kept in numba's cache)..."
    )
    with note_if_slow(note, enabled=not quiet):
        warm()


@command("design")
def _design(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..design.report import DESIGN_FOLDER, write_report
    from ..design.search import search
    from ..design.task import load_task
    from ..errors import DesignError, UsageError
    from ..modules.catalog import Catalog

    if args.top < 1:
        raise UsageError(f"--top: expected at least 1 design, got {args.top}")
    catalog = Catalog.default().with_paths(args.catalog) if args.catalog else None
    task = load_task(args.task, catalog)
    out = Path(args.out) if args.out else Path("design") / _folder(task.name)
    if out.exists() or out.is_symlink():  # refused now rather than after the search
        why = DESIGN_FOLDER.why_not(out)
        if why is not None:
            raise DesignError(
                f"{out} is not empty and not a modrobot design folder: {why}; choose another "
                "output folder (-o), or move those files away"
            )
    console = new_console()
    _warm(quiet=args.quiet)
    bar = _Bar(args.budget, enabled=not args.quiet and console.is_terminal, console=console)
    try:
        result = search(
            task,
            budget=args.budget,
            seed=args.seed,
            workers=args.workers,
            backend=args.backend,
            method=args.method,
            progress=bar.update,
            top=args.top,
            catalog=catalog,
            address=args.address,
        )
    finally:
        bar.close()
    written = write_report(result, out, catalog=catalog, pictures=not args.no_pictures)
    for warning in written["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    space = "uncounted" if result.space_size is None else f"{result.space_size:,}"
    how = "exhaustive, exact" if result.exact else f"{result.method} search, seed {args.seed}"
    print(
        f"searched {task.name}: {result.evaluations:,} of {space} candidates evaluated "
        f"({how}), {result.elapsed:.1f} s"
    )
    if not result.feasible:
        raise DesignError(f"{result.failure()} (report: {out / 'report.md'})")
    print(result.summary())
    print(f"  {out / 'report.md'}")
    print(f"  {out / 'design_1.yaml'}")
    return 0


def _folder(name: str) -> str:
    from ..design.report import robot_name

    return robot_name(name, 0)[:-2]


class _Bar:
    """The search's progress bar: evaluations done of the budget, the best design so far
    on a line below it (off when not a terminal, or with ``--quiet``)."""

    def __init__(self, budget: int | None, enabled: bool, console: Any) -> None:
        from .._progress import InfoBar

        self._bar = InfoBar(
            "design", budget, enabled=enabled, console=console, refresh_per_second=4
        )

    def update(self, done: int, total: int, best: Any) -> None:
        info = None
        if best is not None:
            state = "feasible" if best.feasible else f"closest, {best.tightest}"
            info = f"best {best.objective:.4g} ({state}): {best.candidate.describe()}"
        self._bar.update(done, info, total=total)

    def close(self) -> None:
        self._bar.close()
