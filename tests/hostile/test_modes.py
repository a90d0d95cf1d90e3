"""Every file a command writes has the mode the umask gives (0644 under umask 022), as
builds always had: none is left at mkstemp's 0600."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from modrobot.cli import main
from tests.conftest import EXAMPLES

SCARA4 = str(EXAMPLES / "scara_4dof.yaml")

# (command, its arguments with OUT for the output path)
COMMANDS: list[tuple[str, list[str]]] = [
    ("build", ["build", SCARA4, "-o", "OUT"]),
    ("workspace", ["workspace", SCARA4, "--samples", "2000", "-o", "OUT"]),
    ("render", ["render", SCARA4, "-o", "OUT/robot.png"]),
    ("generate", ["generate", str(EXAMPLES / "families" / "scara.yaml"), "-n", "2", "-o", "OUT"]),
    (
        "evaluate",
        ["evaluate", str(EXAMPLES / "pretrained"), "--episodes", "1", "--out", "OUT"],
    ),
]


@pytest.fixture
def umask_022() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


@pytest.mark.parametrize(("name", "argv"), COMMANDS, ids=[c[0] for c in COMMANDS])
def test_written_files_follow_the_umask(
    name: str, argv: list[str], tmp_path: Path, umask_022: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each file the command wrote is 0644 and each folder 0755 under umask 022."""
    out = tmp_path / "out"
    if name == "render":
        out.mkdir()
        monkeypatch.setenv("MUJOCO_GL", os.environ.get("MUJOCO_GL", "egl"))
    code = main([a.replace("OUT", str(out)) for a in argv])
    assert code == 0
    written = list(out.rglob("*"))
    assert any(p.is_file() for p in written)
    for p in written:
        mode = stat.S_IMODE(p.stat().st_mode)
        assert mode == (0o755 if p.is_dir() else 0o644), f"{p.relative_to(out)}: {mode:o}"
