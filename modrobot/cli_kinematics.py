"""Kinematics subcommands of the ``modrobot`` command line (registered by ``cli.py``).

Keep imports of heavy libraries inside the handlers: ``modrobot build`` imports this file.
"""

from __future__ import annotations

from typing import Any


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
