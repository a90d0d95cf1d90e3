"""docs/kinematics.md runs as written: its Python blocks, files and commands, in order."""

from __future__ import annotations

import os
import re
import shlex
import shutil
from pathlib import Path

import pytest

from modrobot.cli import main
from tests.conftest import ROOT

DOC = ROOT / "docs" / "kinematics.md"
BLOCK = re.compile(r"```(python|console|yaml)\n(.*?)```", re.S)
TINY = re.compile(r"\d\.\de-(?:0[7-9]|[1-9]\d)")
"""Numbers below 1e-6 in printed output: rounding noise, compared as such."""
EXIT = re.compile(r"\(exit status (\d+)\)")
"""A line ``(exit status N)`` after a command's output: it exits N, not 0."""


def _normal(line: str) -> str:
    return TINY.sub("<tiny>", line.rstrip())


def test_kinematics_doc_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every python block runs (in one namespace), every `# file:` block is written, and
    every `$ modrobot ...` command exits 0 (or the ``(exit status N)`` shown) printing the
    lines shown after it."""
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.delenv("UR5", raising=False)
    namespace: dict = {}
    counts = {"python": 0, "console": 0, "file": 0}
    for kind, body in BLOCK.findall(DOC.read_text()):
        first, _, rest = body.partition("\n")
        if first.startswith("# file: "):
            Path(first[len("# file: ") :].strip()).write_text(rest)
            counts["file"] += 1
        elif kind == "python":
            exec(compile(body, str(DOC), "exec"), namespace)
            counts["python"] += 1
        elif kind == "console":
            commands: list[tuple[str, list[str]]] = []
            for line in body.splitlines():
                if line.startswith("$ "):
                    commands.append((line[2:], []))
                else:
                    commands[-1][1].append(line)
            for command, shown in commands:
                argv = shlex.split(os.path.expandvars(command))
                assert argv[0] == "modrobot"
                status = [int(m[1]) for line in shown if (m := EXIT.fullmatch(line))]
                expected = [line for line in shown if not EXIT.fullmatch(line)]
                capsys.readouterr()
                assert main(argv[1:]) == (status[0] if status else 0), command
                out = [_normal(line) for line in capsys.readouterr().out.splitlines()]
                for line in expected:
                    assert _normal(line) in out, f"{command}: {line!r} not in {out}"
                counts["console"] += 1
    assert counts == {"python": 8, "console": 7, "file": 2}
