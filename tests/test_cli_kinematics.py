"""The kinematics subcommands are registered without slowing `modrobot build` down."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from modrobot.cli import build_parser
from tests.conftest import EXAMPLES


def test_the_kinematics_subcommands_are_registered() -> None:
    """ik, workspace, render, view and import-urdf are subcommands of modrobot."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert {"ik", "workspace", "render", "view", "import-urdf"} <= set(sub.choices)


def test_build_imports_no_plotting_nor_mesh_library(tmp_path: Path) -> None:
    """`modrobot build` imports neither matplotlib, trimesh, yourdfpy nor an OpenGL
    binding: they are loaded by the subcommands that need them."""
    script = (
        "import sys\n"
        "from modrobot.cli import main\n"
        f"assert main(['build', {str(EXAMPLES / 'scara_4dof.yaml')!r}, '-o', "
        f"{str(tmp_path / 'b')!r}]) == 0\n"
        "heavy = [m for m in ('matplotlib', 'trimesh', 'yourdfpy', 'OpenGL', 'torch') "
        "if m in sys.modules]\n"
        "print('HEAVY=' + ','.join(heavy))\n"
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert run.stdout.strip().splitlines()[-1] == "HEAVY="
