"""``modrobot view --web``: it prints its address, serves the page, stops cleanly on
Ctrl-C; the browser viewer's options only with --web; errors as one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

from modrobot.cli import main
from tests.conftest import EXAMPLES, ROOT

ARM = str(EXAMPLES / "arm_6dof.yaml")


@pytest.mark.parametrize("option", [["--port", "8081"], ["--host", "0.0.0.0"], ["--run", "x"]])
def test_the_web_options_need_web(option: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """--port, --host and --run without --web are one error line, exit 2."""
    assert main(["view", ARM, *option]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {option[0]}: only with --web (the browser viewer)\n"


def test_a_run_on_another_robot_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    """--run with a run trained on other robots: one error line naming them, exit 2."""
    pytest.importorskip("gymnasium")
    run = str(EXAMPLES / "pretrained")
    assert main(["view", ARM, "--web", "--port", "0", "--run", run]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --run ") and "scara_3dof, scara_4dof" in err
    assert err.count("\n") == 1


def test_it_prints_its_address_serves_and_stops_on_ctrl_c() -> None:
    """As a program: one line with the URL (127.0.0.1, the bound port), the page loads
    from it, and SIGINT stops it with exit status 0 and no traceback."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # Ctrl-C as a terminal gives it, whatever this process inherited: a background job
    # of a non-interactive shell ignores SIGINT, and so would the viewer it starts
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    proc = subprocess.Popen(
        [sys.executable, "-m", "modrobot", "view", ARM, "--web", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=env,
    )
    signal.signal(signal.SIGINT, inherited)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("viewer of arm_6dof at http://127.0.0.1:"), line
        url = line.split(" at ")[1].split()[0]
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "Traceback" not in out
    assert err.strip().endswith("stopped")


@pytest.mark.parametrize(
    ("values", "says"),
    [
        (["0.1"], "error: --q: expected 6 values (one per joint: "),
        (["0", "0", "nan", "0", "0", "0"], "error: --q: expected finite values, got "),
        (["0", "0", "inf", "0", "0", "0"], "error: --q: expected finite values, got "),
    ],
)
@pytest.mark.parametrize("web", [True, False])
def test_wrong_joint_values_are_refused_before_serving(
    values: list[str], says: str, web: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    """--q with the wrong count (the line names the joints) or a value not finite: one
    error line naming --q, exit 2, for the browser viewer and MuJoCo's."""
    argv = ["view", ARM, *(["--web", "--port", "0"] if web else []), "--q", *values]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(says) and err.count("\n") == 1
