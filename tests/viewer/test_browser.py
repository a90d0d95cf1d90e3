"""The browser viewer in a real browser (headless Chromium): the page draws the robot, a
joint set through the page moves it, a target typed in the page is reached by the
viewer's inverse kinematics (checked with Pinocchio), and so is the target dragged with
the mouse; the page's button draws the workspace.

``MODROBOT_DOCS_IMG=1`` also writes the page's screenshot to ``docs/img/viewer.png``.
"""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.viewer import Viewer
from tests.conftest import EXAMPLES, ROOT
from tests.viewer.chromium import (
    BrowserUnavailable,
    changed,
    drag,
    on_canvas,
    open_viewer,
    quit_browser,
    redrawn,
    row,
    settled,
    start_browser,
    wait_for,
)
from tests.viewer.oracle import pinocchio_position

pytestmark = pytest.mark.slow

ARM = EXAMPLES / "hebi" / "t_series_7dof.yaml"


@pytest.fixture(scope="module")
def asm() -> Assembly:
    return Assembly.from_yaml(ARM)


@pytest.fixture(scope="module")
def viewer(asm: Assembly):
    v = Viewer(asm, port=0)
    yield v
    v.stop()


@pytest.fixture(scope="module")
def page(viewer: Viewer):
    """A headless Chromium showing the viewer's page."""
    try:
        # smaller without the docs picture: WebGL is drawn in software
        driver = start_browser(
            *((1200, 800) if os.environ.get("MODROBOT_DOCS_IMG") else (1000, 700))
        )
    except BrowserUnavailable as e:
        pytest.skip(f"no headless browser: {e}")
    try:
        open_viewer(driver, viewer)
        yield driver
    finally:
        quit_browser(driver)


def test_the_page_draws_the_robot(viewer: Viewer, page) -> None:
    """With the robot, the canvas differs from the empty scene's (the robot hidden) in
    a visible part of it, and the robot's colours are drawn (the HEBI housings' red)."""
    viewer.set_q(viewer.kin.neutral())
    shown = settled(page)
    viewer.robot.visible = False
    try:
        empty = redrawn(page, shown)
    finally:
        viewer.robot.visible = True
    assert changed(shown, empty) > 0.005

    def red(image: np.ndarray) -> float:
        return float(np.mean((image[..., 0] > 150) & (image[..., 1] < 90) & (image[..., 2] < 90)))

    assert red(shown) > red(empty) + 0.001  # the target's x arrow is red too


def test_a_joint_set_through_the_page_moves_the_drawn_robot(viewer: Viewer, page) -> None:
    """Arrow keys on a joint's slider thumb (the DOM) change that joint, only it, by 50
    steps; the drawn pose changes; the page's readout shows the new end-effector position."""
    from selenium.webdriver.common.keys import Keys

    viewer.set_q(viewer.kin.neutral())
    before = settled(page)
    slider = viewer.sliders[1]
    expected = 50 * slider.step
    thumb = row(page, viewer.kin.joint_names[1]).find_element("css selector", "[role=slider]")
    thumb.send_keys(Keys.ARROW_RIGHT * 50)
    wait_for(lambda: abs(viewer.q[1] - expected) < 1e-4, what="the joint to move")
    q = viewer.q
    assert np.allclose(np.delete(q, 1), 0.0)
    after = redrawn(page, before)
    assert changed(after, before) > 0.002
    x, y, z = pinocchio_position(viewer.asm, q)
    text = f"{x:.4f}, {y:.4f}, {z:.4f}"
    wait_for(lambda: text in page.find_element("tag name", "body").text, what="the readout")


def test_a_target_typed_in_the_page_is_reached(viewer: Viewer, asm: Assembly, page) -> None:
    """A target typed in the page's target fields moves the target and the robot: the
    viewer's pose puts the end effector there to 1e-4 m (Pinocchio, a model built from
    the URDF here); the drawn pose changes."""
    from selenium.webdriver.common.keys import Keys

    viewer.set_q(viewer.kin.neutral())
    before = settled(page)
    goal = np.array([0.45, 0.25, 0.3])
    fields = row(page, "Target [m]").find_elements(
        "css selector", "input.mantine-NumberInput-input"
    )
    assert len(fields) == 3
    for field, value in zip(fields, goal, strict=True):
        field.send_keys(Keys.CONTROL, "a", Keys.NULL)  # select what is there
        field.send_keys(str(value), Keys.TAB)
    wait_for(
        lambda: (
            np.allclose(viewer.target, goal)
            and np.linalg.norm(pinocchio_position(asm, viewer.q) - goal) < 1e-4
        ),
        what="the end effector to reach the target",
    )
    assert viewer.last_ik is not None and viewer.last_ik.success
    after = redrawn(page, before)
    assert changed(after, before) > 0.002


def test_the_target_dragged_with_the_mouse_is_reached(viewer: Viewer, asm: Assembly, page) -> None:
    """Dragging the target's vertical arrow with the mouse (pointer events on the canvas)
    raises the target, x and y unchanged; the viewer's pose reaches it to 1e-4 m
    (Pinocchio); the drawn pose changes."""
    # the point the camera looks at: in the middle of the canvas, clear of the panel
    start = np.array(viewer.server.initial_camera.look_at, dtype=float)
    result = viewer.move_target(start)
    assert result is not None and result.success
    before = settled(page)
    up = np.array([0.0, 0.0, 1.0])
    grip = start + 0.6 * viewer.target_handle.scale * up
    drag(page, on_canvas(page, viewer, grip), on_canvas(page, viewer, grip + 0.1 * up))
    wait_for(
        lambda: (
            viewer.target[2] > start[2] + 0.03
            and np.linalg.norm(pinocchio_position(asm, viewer.q) - viewer.target) < 1e-4
        ),
        what="the target to rise and the end effector to reach it",
    )
    assert viewer.target[:2] == pytest.approx(start[:2], abs=1e-6)
    after = redrawn(page, before)
    assert changed(after, before) > 0.002


def test_the_workspace_button_draws_the_cloud(viewer: Viewer, page) -> None:
    """Clicking the page's workspace button samples the workspace and draws it; the
    checkbox hides it again."""
    from selenium.webdriver.common.by import By

    before = settled(page)
    button = page.find_element(By.XPATH, "//button[normalize-space(.)='Sample the workspace']")
    button.click()
    wait_for(lambda: viewer.cloud is not None, what="the workspace cloud")
    assert viewer.workspace_toggle.value
    drawn = redrawn(page, before, 0.01)
    assert changed(drawn, before) > 0.01
    if os.environ.get("MODROBOT_DOCS_IMG"):
        _save_docs_picture(page)
    viewer.workspace_toggle.value = False
    assert viewer.cloud is not None and not viewer.cloud.visible
    hidden = redrawn(page, drawn, 0.01)
    assert changed(hidden, before) < changed(drawn, before) / 2


def _save_docs_picture(page) -> None:
    """The whole page (scene and panel) as docs/img/viewer.png."""
    from PIL import Image

    from modrobot._files import write_atomic

    image = Image.open(io.BytesIO(page.get_screenshot_as_png())).convert("RGB")
    out = io.BytesIO()
    image.save(out, format="PNG", optimize=True)
    write_atomic(ROOT / "docs" / "img" / "viewer.png", out.getvalue())
