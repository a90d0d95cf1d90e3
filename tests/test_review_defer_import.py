"""The deferred glfw is the loaded one to its users: what they set on it before or after
it loads reaches the module its functions read."""

from __future__ import annotations

import subprocess
import sys

import pytest

CODE = """
import sys
import modrobot, mujoco
import glfw
glfw.ERROR_REPORTING = "ignore"  # before it loads: kept
glfw.get_version_string  # loads it
real = sys.modules["glfw"]
before = (glfw.ERROR_REPORTING, real.ERROR_REPORTING)
glfw.ERROR_REPORTING = "log"  # after: set on the loaded module
after = (glfw.ERROR_REPORTING, real.ERROR_REPORTING)
real.ERROR_REPORTING = "raise"  # the loaded module's own change: seen through it
seen = glfw.ERROR_REPORTING
print(*before, *after, seen, "init" in dir(glfw))
"""


def test_settings_made_on_the_deferred_module_reach_the_loaded_one() -> None:
    pytest.importorskip("glfw")
    out = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["ignore", "ignore", "log", "log", "raise", "True"]
