"""The ``view`` subcommand of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`): MuJoCo's interactive viewer.

Keep imports of heavy libraries inside the handlers: ``modrobot build`` imports this file.
"""

from __future__ import annotations

import argparse
from typing import Any

from . import command, load_assembly, parse_floats


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser("view", help="MuJoCo's interactive viewer (needs a display)")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("--q", nargs="+", metavar="Q", help="joint values (default: home)")


@command("view")
def _view(args: argparse.Namespace) -> int:
    from ..kinematics.render import view

    asm = load_assembly(args)
    view(asm, parse_floats(args.q, "--q") if args.q else None)
    return 0
