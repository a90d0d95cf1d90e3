"""The ``view`` subcommand of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`): MuJoCo's interactive viewer, or with ``--web`` the
browser viewer (:mod:`modrobot.viewer`, on viser).

Keep imports of heavy libraries inside the handlers: ``modrobot build`` imports this file.
"""

from __future__ import annotations

import argparse
from typing import Any

from ..errors import UsageError
from . import command, load_assembly, parse_floats

_WEB_ONLY = ("port", "host", "run")


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser(
        "view",
        help="MuJoCo's interactive viewer (needs a display), or --web: a browser viewer",
        description="Show a robot: MuJoCo's interactive viewer, or with --web a browser "
        "viewer (sliders, a draggable target that inverse kinematics follows, the "
        "workspace, a trained policy's episodes). The browser viewer prints its address "
        "and serves until Ctrl-C.",
    )
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("--q", nargs="+", metavar="Q", help="joint values (default: home)")
    p.add_argument("--web", action="store_true", help="serve the browser viewer instead")
    p.add_argument(
        "--host",
        metavar="ADDR",
        help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0: all)",
    )
    p.add_argument(
        "--port", type=int, metavar="P", help="port to listen on (default 8080; 0: any free)"
    )
    p.add_argument(
        "--run",
        metavar="RUN_DIR",
        help="a trained run whose policy plays episodes toward the target (needs the "
        "'learning' extra)",
    )


@command("view")
def _view(args: argparse.Namespace) -> int:
    if args.web:
        return _web(args)
    given = [f"--{name}" for name in _WEB_ONLY if getattr(args, name) is not None]
    if given:
        raise UsageError(f"{given[0]}: only with --web (the browser viewer)")
    from ..kinematics.render import view

    asm = load_assembly(args)
    view(asm, _joint_values(args, asm))
    return 0


def _web(args: argparse.Namespace) -> int:
    import sys

    from ..viewer import HOST, PORT, Viewer

    asm = load_assembly(args)
    if args.run is not None:
        from .learning import need_learning

        need_learning("modrobot view --run", ("gymnasium",))
    viewer = Viewer(
        asm,
        host=args.host if args.host is not None else HOST,
        port=args.port if args.port is not None else PORT,
        run=args.run,
        q=_joint_values(args, asm),
    )
    try:
        print(f"viewer of {asm.name} at {viewer.url} (Ctrl-C stops)", flush=True)
        viewer.wait()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        _ignore_interrupts()  # a second Ctrl-C while stopping: stop anyway
        viewer.stop()
    return 0


def _joint_values(args: argparse.Namespace, asm: Any) -> list[float] | None:
    """The joint values of ``--q`` (``None``: home), one finite value per joint.

    Raises:
        UsageError: Not numbers, not one per joint, or not finite.
    """
    import math

    if not args.q:
        return None
    q = parse_floats(args.q, "--q")
    if len(q) != asm.dof:
        raise UsageError(
            f"--q: expected {asm.dof} values (one per joint: {', '.join(asm.joint_names)}), "
            f"got {len(q)}"
        )
    if not all(math.isfinite(v) for v in q):
        raise UsageError(f"--q: expected finite values, got {' '.join(f'{v:g}' for v in q)}")
    return q


def _ignore_interrupts() -> None:
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
