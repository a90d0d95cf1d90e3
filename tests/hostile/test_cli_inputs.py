"""Hostile and careless command lines, as data: each exits with the status shown and says
what is wrong in one line, never with a traceback nor a library's warning."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from modrobot.cli import main
from tests.conftest import EXAMPLES

SCARA4 = str(EXAMPLES / "scara_4dof.yaml")
SCARA3 = str(EXAMPLES / "scara_3dof.yaml")

KINEMATICS: list[tuple[list[str], int, str]] = [
    # ik: an unreachable target is not a success (exit 3), with the best residual
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.3"], 3, "0.186800 m away"),
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.3", "--json"], 3, '"residual": 0.18679'),
    # ik: absurd or non-finite input is refused, without NumPy overflow warnings
    (["ik", SCARA4, "--target", "1e308", "0", "0"], 2, "1e+308"),
    (["ik", SCARA4, "--target", "1e7", "0", "0"], 2, "within ±1e+06 m"),
    (["ik", SCARA4, "--target", "nan", "0", "0"], 2, "--target: expected finite"),
    (["ik", SCARA4, "--target", "inf", "0", "0"], 2, "--target: expected finite"),
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.48", "--tol", "inf"], 2, "--tol"),
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.48", "--tol", "nan"], 2, "--tol"),
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.48", "--rpy", "nan", "0", "0"], 2, "--rpy"),
    (["ik", SCARA4, "--target", "0.3", "0.2", "0.48", "--q0", "inf", "0", "0", "0"], 2, "--q0"),
    # fk: values far outside the joint limits are computed, with a warning naming them
    (["fk", SCARA4, "--q", "100", "0", "0", "0"], 0, "j1_joint = 100 is outside its limits"),
    (["fk", SCARA4, "--q", "0", "0", "0", "-7"], 0, "j4_joint = -7 is outside its limits"),
    (["fk", SCARA4, "--q", "nan", "0", "0", "0"], 2, "finite"),
    # workspace: the number of samples is bounded
    (["workspace", SCARA4, "--samples", "1000000000"], 2, "at most 1000000"),
    (["workspace", SCARA4, "--samples", "0"], 2, "--samples"),
    (["workspace", SCARA4, "--samples", "100", "--above-floor", "-o", "ws"], 0, "below the floor"),
]


@pytest.mark.parametrize(("argv", "status", "fragment"), KINEMATICS)
def test_kinematics_inputs(
    argv: list[str],
    status: int,
    fragment: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NumPy overflow warning fails the command
        assert main(argv) == status
    out, err = capsys.readouterr()
    assert fragment in out + err
    assert "Traceback" not in err and "Warning" not in err
    if status == 2:
        assert err.startswith("error: ") and err.count("\n") == 1
    if status == 3:
        assert "not reachable" in out or '"success": false' in out


def _chain(joints: int, module: str = "revolute") -> str:
    """A spec of ``joints`` joint modules on a fixed base, ending in a tool flange."""
    items = "".join(f"  - {module}\n" for _ in range(joints))
    return f"name: long\nmodules:\n  - fixed_base\n{items}  - tool_flange\n"


SPECS: list[tuple[str, list[str], int, str]] = [
    # a 2,000-joint chain is refused at resolve time, before any expansion
    (_chain(2000), ["build"], 2, "at most 160 modules, got 2002"),
    (_chain(65), ["build"], 2, "at most 64 joints (degrees of freedom), got 65"),
    (_chain(65), ["info"], 2, "at most 64 joints"),
    # two bare joints: the massless body between them is named, and what to do
    (
        "name: bare\nmodules:\n  - fixed_base\n  - bare_revolute\n  - bare_revolute\n"
        "  - link\n  - tool_flange\n",
        ["build"],
        2,
        "'j1' (bare_revolute) and 'j2' (bare_revolute)",
    ),
    # a colour out of range names the value and the range
    (
        "name: c\nmodules:\n  - fixed_base\n  - {module: elbow, color: [1, 2, 3, 4]}\n"
        "  - tool_flange\n",
        ["build"],
        2,
        "got [1, 2, 3, 4], whose green 2 is outside [0, 1]",
    ),
]


@pytest.mark.parametrize(
    ("spec", "argv", "status", "fragment"), SPECS, ids=[f"{a[0]}-{f}" for _, a, _, f in SPECS]
)
def test_spec_inputs(
    spec: str,
    argv: list[str],
    status: int,
    fragment: str,
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "spec.yaml").write_text(spec)
    assert main([*argv, "spec.yaml"]) == status
    err = capsys.readouterr().err
    assert fragment in err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_osmesa_without_the_library_ends_cleanly(tmp_path: Path) -> None:
    """MUJOCO_GL=osmesa where OSMesa is missing (or at exit): one error line, no
    ignored-exception traceback from MuJoCo's GL context."""
    import ctypes.util
    import os
    import subprocess
    import sys

    if ctypes.util.find_library("OSMesa"):
        pytest.skip("OSMesa is installed here")
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    run = subprocess.run(
        [sys.executable, "-m", "modrobot", "render", SCARA3, "-o", str(tmp_path / "r.png")],
        env=env,
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=False,
    )
    assert run.returncode == 2, run.stderr
    assert run.stderr.startswith("error: no OpenGL context") and run.stderr.count("\n") == 1
    assert "Exception ignored" not in run.stderr and "Traceback" not in run.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
