"""``python -m modrobot`` runs the command line."""

from .cli import run

run()
