"""The wheel ships the catalog: a non-editable install builds the SCARA from anywhere."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from tests.conftest import EXAMPLES, ROOT


@pytest.mark.slow
def test_non_editable_install_builds_from_another_directory(tmp_path: Path) -> None:
    """`pip install .` into a fresh venv, then `modrobot build examples/scara_4dof.yaml`
    from an unrelated folder works, with the catalog found inside the installed package.

    The fresh venv gets modrobot only; its dependencies are borrowed from this environment
    through a .pth file, so the test needs no download beyond the build backend.
    """
    env = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env)
    python = env / "bin" / "python"
    site = Path(
        subprocess.check_output(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            text=True,
        ).strip()
    )
    borrowed = sysconfig.get_paths()["purelib"]
    # addsitedir also runs that folder's own .pth files (cmeel's, for Pinocchio)
    (site / "zz_borrowed_dependencies.pth").write_text(
        f"import site; site.addsitedir({borrowed!r})\n"
    )
    subprocess.run(
        [str(python), "-m", "pip", "install", "--quiet", "--no-deps", str(ROOT)],
        check=True,
        capture_output=True,
        text=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    where = subprocess.check_output(
        [
            str(python),
            "-c",
            "import modrobot; from modrobot.modules import "
            "builtin_catalog_path as p; print(modrobot.__file__); print(p())",
        ],
        cwd=elsewhere,
        text=True,
    ).split()
    assert all(str(site) in w for w in where), where
    run = subprocess.run(
        [str(env / "bin" / "modrobot"), "build", str(EXAMPLES / "scara_4dof.yaml"), "-o", "out"],
        cwd=elsewhere,
        check=False,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert (elsewhere / "out" / "robot.xml").is_file()
    assert "4 DoF" in run.stdout
    assert sys.prefix not in where[0]
