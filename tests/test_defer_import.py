"""modrobot's import defers glfw's (MuJoCo imports it; its shared library loads on use)."""

from __future__ import annotations

import subprocess
import sys

import pytest

CODE = """
import sys
import modrobot, mujoco
deferred = "glfw.library" not in sys.modules
import glfw
still = "glfw.library" not in sys.modules
init = glfw.init
from mujoco.glfw import glfw as seen
loaded = "glfw.library" in sys.modules
print(deferred, still, loaded, seen.init is init, sys.modules["glfw"].init is init)
"""


def test_glfw_loads_on_first_use() -> None:
    pytest.importorskip("glfw")
    out = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["True", "True", "True", "True", "True"]


def test_a_module_loaded_already_is_left_alone() -> None:
    from modrobot._lazy import defer_import

    before = sys.modules["modrobot"]
    defer_import("modrobot")
    assert sys.modules["modrobot"] is before


def test_a_missing_module_is_not_deferred() -> None:
    from modrobot._lazy import defer_import

    defer_import("no_such_module_xyz")
    assert "no_such_module_xyz" not in sys.modules
