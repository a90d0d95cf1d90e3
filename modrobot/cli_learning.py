"""Learning subcommands of the ``modrobot`` command line (registered by ``cli.py``).

torch and gymnasium are imported inside the handlers only: ``modrobot build`` imports this
file and must not import them.
"""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
