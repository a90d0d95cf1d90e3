"""Without the learning extra: ``generate`` works (it imports neither torch nor gymnasium);
``train``, ``evaluate`` and ``export`` say which extra to install, exit status 2."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import EXAMPLES, ROOT

BLOCK = """
import sys
sys.modules["torch"] = None
sys.modules["gymnasium"] = None
from modrobot.cli import main
code = main(sys.argv[1:])
leaked = sorted(m for m in ("torch", "gymnasium") if sys.modules.get(m) is not None)
assert not leaked, leaked
sys.exit(code)
"""


def run_blocked(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", BLOCK, *args],
        check=False,
        capture_output=True,
        text=True,
        cwd=cwd,
        env={
            "PYTHONPATH": str(ROOT),
            "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
            "MODROBOT_CACHE_DIR": os.environ["MODROBOT_CACHE_DIR"],
        },
        timeout=120,
    )


def test_generate_needs_neither_torch_nor_gymnasium(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    done = run_blocked(
        "generate",
        str(EXAMPLES / "families" / "scara.yaml"),
        "-n",
        "2",
        "-o",
        str(out),
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert (out / "tasks.yaml").is_file()


@pytest.mark.parametrize(
    "argv",
    [
        ["train", str(EXAMPLES / "mlsh_scara.yaml"), "--out", "run"],
        ["train", "--resume", "run"],
        ["evaluate", str(EXAMPLES / "pretrained"), "--out", "ev"],
        ["export", str(EXAMPLES / "pretrained"), "-o", "p.ts"],
    ],
    ids=["train", "resume", "evaluate", "export"],
)
def test_learning_commands_name_the_extra(tmp_path: Path, argv: list[str]) -> None:
    done = run_blocked(*argv, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("error: ") and done.stderr.count("\n") == 1, done.stderr
    assert "pip install 'modrobot[learning]'" in done.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_generate_does_not_import_torch_when_installed(tmp_path: Path) -> None:
    code = (
        "import sys\nfrom modrobot.cli import main\n"
        f"assert main(['generate', {str(EXAMPLES / 'families' / 'scara.yaml')!r}, '-n', '1', "
        f"'-o', {str(tmp_path / 'gen')!r}]) == 0\n"
        "assert 'torch' not in sys.modules\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
