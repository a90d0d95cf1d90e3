"""The ``modrobot`` command line.

Exit status: 0 success; 2 the input is wrong (one line ``error: ...`` on stderr, no
traceback); 1 an internal fault (a traceback with ``MODROBOT_DEBUG=1``).
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from .._version import __version__
from ..errors import ModrobotError, UsageError

Command = Callable[[argparse.Namespace], int]
_COMMANDS: dict[str, Command] = {}


def command(name: str) -> Callable[[Command], Command]:
    """Register a subcommand handler."""

    def deco(fn: Command) -> Command:
        _COMMANDS[name] = fn
        return fn

    return deco


class Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one ``error:`` line with exit status 2."""

    def error(self, message: str) -> Any:
        raise UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = Parser(
        prog="modrobot",
        description="Compose modular robots from a catalog; build URDF, MJCF and Pinocchio "
        "models; learn to control them.",
    )
    parser.add_argument("--version", action="version", version=f"modrobot {__version__}")
    parser.add_argument(
        "--catalog",
        action="append",
        default=[],
        metavar="DIR",
        help="extra module folder (repeatable; also $MODROBOT_CATALOG_PATH)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    from . import adapt as cli_adapt
    from . import build as cli_build
    from . import design as cli_design
    from . import hrdf as cli_hrdf
    from . import kinematics as cli_kinematics
    from . import learning as cli_learning
    from . import ros2 as cli_ros2
    from . import view as cli_view

    for extension in (
        cli_build,
        cli_kinematics,
        cli_view,
        cli_hrdf,
        cli_ros2,
        cli_learning,
        cli_design,
        cli_adapt,
    ):
        extension.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    try:
        args, unknown = parser.parse_known_args(list(argv) if argv is not None else None)
        if getattr(args, "rest", None) is not None:  # commands that parse their own options
            args.rest = [*unknown, *args.rest]
        elif unknown:
            parser.error(f"unrecognized arguments: {' '.join(unknown)}")
        if not args.command:
            parser.print_help()
            return 0
        return _COMMANDS[args.command](args)
    except ModrobotError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as e:
        if os.environ.get("MODROBOT_DEBUG"):
            traceback.print_exc()
        else:
            print(
                f"internal error: {type(e).__name__}: {e} (set MODROBOT_DEBUG=1 for a traceback)",
                file=sys.stderr,
            )
        return 1


def run() -> NoReturn:
    """The ``modrobot`` command (and ``python -m modrobot``): :func:`main`, then the exit.

    The objects alive when it starts (the modules imported so far, which live as long as
    the process) are frozen first (``gc.freeze``), so that the garbage collections of the
    command do not go over them again: ``modrobot evaluate`` made a full one while it
    imported gymnasium, some 30 ms. The objects alive at the end are frozen too, so the
    interpreter's last garbage collection skips them: over every module torch and numba
    load, it took about half a second after the work was done. Everything modrobot
    writes is closed and renamed into place before :func:`main` returns, and the streams
    are flushed at exit anyway.
    """
    gc.freeze()  # the modules imported so far: never garbage
    try:
        code = main()
    finally:  # argparse's --help and --version exit from inside main
        gc.freeze()
    sys.exit(code)


# --------------------------------------------------------------------------- shared helpers
# public within cli/: the subcommand modules import them from here
def load_assembly(args: argparse.Namespace) -> Any:
    """The Assembly of ``args.spec``, with the catalogs of ``--catalog`` added."""
    from ..assembly.assembly import Assembly
    from ..modules.catalog import Catalog

    catalog = Catalog.default().with_paths(args.catalog) if args.catalog else None
    return Assembly.from_yaml(args.spec, catalog)


def new_console() -> Any:
    """A rich console without highlighting; when not a terminal, 80 columns wide (or
    ``$COLUMNS``)."""
    from rich.console import Console

    console = Console(highlight=False)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console = Console(highlight=False, width=80)
    return console


def short(value: Any) -> str:
    """A parameter value in a few characters (numbers with ``:g``, lists in brackets)."""
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def new_table(*columns: str, title: str | None = None) -> Any:
    """A rich table with the given columns, in the style of every modrobot table."""
    from rich import box
    from rich.table import Table

    table = Table(*columns, title=title, box=box.SIMPLE_HEAD, title_justify="left")
    return table


def vec(values: Sequence[float], digits: int = 6) -> str:
    """``(x, y, z)`` with ``digits`` decimals."""
    return "(" + ", ".join(f"{v:.{digits}f}" for v in values) + ")"


def parse_floats(values: Sequence[str], what: str) -> list[float]:
    """Numbers from command-line words (space- or comma-separated)."""
    out = []
    for word in values:
        for part in word.replace(",", " ").split():
            try:
                out.append(float(part))
            except ValueError:
                raise UsageError(f"{what}: expected numbers, got {part!r}") from None
    return out


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
