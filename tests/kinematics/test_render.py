"""Pictures: offscreen rendering through EGL shows the robot, framed; clear errors without
OpenGL or a display."""

from __future__ import annotations

import os
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.cli import main
from modrobot.errors import RenderError
from modrobot.kinematics.render import RobotRenderer, encode_png
from tests.conftest import EXAMPLES, ROOT


@pytest.fixture(autouse=True)
def _egl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Render headless through EGL (read when a context is created, not at import)."""
    monkeypatch.setenv("MUJOCO_GL", "egl")


def _decode_png(data: bytes) -> np.ndarray:
    """The RGB pixels of a PNG written by encode_png (8-bit RGB, filter 0 rows)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    pos, raw = 8, b""
    while pos < len(data):
        size = int.from_bytes(data[pos : pos + 4], "big")
        if data[pos + 4 : pos + 8] == b"IDAT":
            raw += data[pos + 8 : pos + 8 + size]
        pos += 12 + size
    rows = np.frombuffer(zlib.decompress(raw), np.uint8).reshape(height, 1 + 3 * width)
    assert np.all(rows[:, 0] == 0)
    return rows[:, 1:].reshape(height, width, 3)


def _robot_mask(renderer: RobotRenderer, q=None) -> np.ndarray:
    """Pixels where the picture with the robot differs from the same view without it."""
    with_robot = renderer.image(q).astype(int)
    without = renderer.image(q, robot=False).astype(int)
    return np.abs(with_robot - without).sum(axis=2) > 24


@pytest.mark.parametrize("example", ["scara_4dof", "arm_6dof"])
def test_the_picture_shows_the_robot_framed(example: str) -> None:
    """The image is not uniform; 1 to 70 % of its pixels show robot geoms (segmentation),
    all of the robot is inside the image, its centre near the middle; hiding the robot
    changes those pixels."""
    asm = Assembly.from_yaml(EXAMPLES / f"{example}.yaml")
    renderer = RobotRenderer(asm, 320, 240)
    try:
        image = renderer.image()
        assert image.shape == (240, 320, 3) and image.dtype == np.uint8
        assert image.reshape(-1, 3).std(axis=0).max() > 10
        robot = np.isin(renderer.geom_ids(), renderer.robot_geoms)
        changed = _robot_mask(renderer)
    finally:
        renderer.close()
    assert 0.01 < robot.mean() < 0.7
    rows, cols = np.nonzero(robot)
    assert rows.min() > 0 and cols.min() > 0 and rows.max() < 239 and cols.max() < 319
    centre = ((rows.min() + rows.max()) / 2 / 240, (cols.min() + cols.max()) / 2 / 320)
    assert 0.3 < centre[0] < 0.7 and 0.3 < centre[1] < 0.7
    assert changed[robot].mean() > 0.95  # robot pixels differ from the background


def test_another_configuration_gives_another_picture(scara4: Assembly) -> None:
    """Moving the joints moves the robot's pixels."""
    renderer = RobotRenderer(scara4, 160, 120)
    try:
        home, bent = _robot_mask(renderer), _robot_mask(renderer, [1.5, -1.5, 1.5, -1.5])
    finally:
        renderer.close()
    assert (home != bent).mean() > 0.01


def test_png_encoding_round_trips() -> None:
    """encode_png writes the pixels it is given."""
    rgb = np.random.default_rng(0).integers(0, 256, (7, 5, 3), dtype=np.uint8)
    np.testing.assert_array_equal(_decode_png(encode_png(rgb)), rgb)


def test_cli_render_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`modrobot render` writes a PNG of the requested size showing more than the floor."""
    out = tmp_path / "robot.png"
    code = main(
        [
            "render",
            str(EXAMPLES / "scara_4dof.yaml"),
            "--q",
            "0.5",
            "-0.5",
            "1",
            "0",
            "-o",
            str(out),
            "--width",
            "200",
            "--height",
            "150",
        ]
    )
    assert code == 0 and str(out) in capsys.readouterr().out
    pixels = _decode_png(out.read_bytes())
    assert pixels.shape == (150, 200, 3) and pixels.std() > 10
    assert main(["render", str(EXAMPLES / "scara_4dof.yaml"), "-o", str(tmp_path / "r.jpg")]) == 2


def _run(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "modrobot", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        check=False,
    )


def test_without_opengl_render_is_a_clear_error(tmp_path: Path) -> None:
    """With no usable EGL driver (none where libglvnd looks), `modrobot render` exits 2
    with one line saying what to install, and writes nothing."""
    env = {**os.environ, "MUJOCO_GL": "egl", "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent.json"}
    out = tmp_path / "robot.png"
    run = _run(["render", str(EXAMPLES / "scara_3dof.yaml"), "-o", str(out)], env)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: no OpenGL context")
    assert "libegl1" in lines[0] and "Traceback" not in run.stderr
    assert not out.exists()


def test_an_unknown_backend_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """MUJOCO_GL set to something that is no backend is reported as such."""
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(RenderError, match="MUJOCO_GL='vulkan' is not an OpenGL backend"):
        RobotRenderer(Assembly.from_yaml(EXAMPLES / "scara_3dof.yaml"), 64, 64)


def test_view_without_a_display_points_to_render(capsys: pytest.CaptureFixture[str]) -> None:
    """`modrobot view` with no display exits 2 and suggests `modrobot render`."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    run = _run(["view", str(EXAMPLES / "scara_3dof.yaml")], env)
    assert run.returncode == 2
    assert "no display" in run.stderr and "modrobot render" in run.stderr
