"""ROS 2 subcommand of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`): ``export-ros2``.

Keep imports of heavy libraries inside the handlers: every command imports this file.
"""

from __future__ import annotations

import argparse
from collections import Counter
from typing import Any

from . import command, load_assembly


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser(
        "export-ros2",
        help="write a ROS 2 description package (ros2_control, MoveIt SRDF, launch files)",
        description="Write a ROS 2 description package of a spec, as ros2 pkg create and the "
        "MoveIt Setup Assistant leave it: package.xml, CMakeLists.txt, the xacro description "
        "with a ros2_control block, controllers, SRDF with planning groups and disabled "
        "collision pairs, joint limits, kinematics, launch files and meshes. An existing DIR "
        "is replaced only when export-ros2 wrote it.",
    )
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument("-o", "--out", metavar="DIR", help="package folder (default ros2/<name>)")
    p.add_argument("--name", metavar="PKG", help="package name (default: the robot's name)")
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help="random configurations searched for link pairs never in collision "
        "(default 10000, as the MoveIt Setup Assistant)",
    )
    p.add_argument(
        "--margin",
        type=float,
        default=None,
        metavar="M",
        help="distance under which two links count as in collision in that search [m] "
        "(default 0.05; 0 is the Setup Assistant's rule, which can miss rare contacts)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of those configurations")
    p.add_argument(
        "--maintainer",
        metavar="'NAME <EMAIL>'",
        help="the package's maintainer (default 'modrobot user <user@example.com>')",
    )
    p.add_argument("--license", default="Apache-2.0", help="the package's licence (SPDX)")


@command("export-ros2")
def _export_ros2(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..assembly.outputs.ros2 import Maintainer, check_package_name, export_ros2
    from ..assembly.outputs.ros2.collisions import MARGIN, REASONS, SAMPLES

    asm = load_assembly(args)
    where = "--name" if args.name is not None else f"{asm.source or 'the robot'}: name"
    name = check_package_name(args.name if args.name is not None else asm.name, where)
    maintainer = Maintainer.parse(args.maintainer) if args.maintainer else None
    out = Path(args.out) if args.out else Path("ros2") / name
    result = export_ros2(
        asm,
        out,
        name,
        samples=SAMPLES if args.samples is None else args.samples,
        seed=args.seed,
        margin=MARGIN if args.margin is None else args.margin,
        maintainer=maintainer,
        license_id=args.license,
    )
    reasons = Counter(p.reason for p in result.disabled)
    pairs = ", ".join(f"{reasons[r]} {r.lower()}" for r in REASONS)
    groups = ", ".join(result.groups.names) or "none"
    print(f"wrote ROS 2 package {result.name}: {asm.dof} joints, {len(result.files)} files")
    print(f"  {result.out_dir}")
    print(f"  planning groups: {groups}")
    print(
        f"  disabled collision pairs ({result.samples} samples, margin {result.margin:g} m): "
        f"{pairs}"
    )
    print(f"  in a colcon workspace: colcon build --packages-select {result.name}")
    return 0
