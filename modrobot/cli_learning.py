"""Learning subcommands of the ``modrobot`` command line (registered by ``cli.py``).

torch and gymnasium are imported inside the handlers only: ``modrobot build`` imports this
file and must not import them.
"""

from __future__ import annotations

import argparse
from typing import Any

from .cli import command


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser("generate", help="sample robots from a family description")
    p.add_argument("family", help="family file (YAML), e.g. examples/families/scara.yaml")
    p.add_argument("-n", type=int, default=8, help="number of robots (default 8)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder")


@command("generate")
def _generate(args: argparse.Namespace) -> int:
    from .cli import UsageError
    from .learning.family import Family

    if args.n < 1:
        raise UsageError(f"-n: expected a positive number of robots, got {args.n}")
    family = Family.from_yaml(args.family)
    rows = family.generate(args.n, args.seed, args.out)
    low, high = family.dof_range()
    print(
        f"generated {len(rows)} robots of family {family.name!r} ({low}-{high} DoF possible) "
        f"in {args.out}"
    )
    for r in rows:
        print(f"  {r['spec']:<24} {r['dof']} DoF  reach {r['reach']:.3f} m")
    return 0
