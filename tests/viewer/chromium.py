"""Headless Chromium driven by selenium, for the browser viewer's tests and benchmark.

Debian's ``chromium`` and ``chromium-driver`` (``scripts/install-test-deps``). As root it
needs ``--no-sandbox``; without the background-networking flags its connections are
refused many at a time; SwiftShader draws the WebGL canvas without a GPU.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = os.environ.get("MODROBOT_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("MODROBOT_CHROMEDRIVER", "/usr/bin/chromedriver")
FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
)


class BrowserUnavailable(Exception):
    """Chromium or its driver cannot start here (the message says why)."""


def start_browser(width: int = 1200, height: int = 800) -> Any:
    """A selenium driver of a new headless Chromium with a fresh profile.

    Raises:
        BrowserUnavailable: selenium, Chromium or chromedriver is missing, or Chromium
            does not start.
    """
    try:
        from selenium import webdriver
        from selenium.common.exceptions import WebDriverException
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise BrowserUnavailable("selenium is not installed (the 'test' extra)") from None
    for path in (CHROMIUM, CHROMEDRIVER):
        if not (Path(path).is_file() and os.access(path, os.X_OK)):
            raise BrowserUnavailable(
                f"{path} not found (Debian's chromium and chromium-driver: "
                "scripts/install-test-deps installs them)"
            )
    profile = tempfile.mkdtemp(prefix="modrobot-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--window-size={width},{height}", f"--user-data-dir={profile}"):
        options.add_argument(flag)
    try:
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    except WebDriverException as e:
        shutil.rmtree(profile, ignore_errors=True)
        first = (e.msg or str(e)).strip().splitlines()[0][:200]
        raise BrowserUnavailable(f"Chromium does not start: {first}") from None
    driver.modrobot_profile = profile
    return driver


def quit_browser(driver: Any) -> None:
    """Close Chromium and remove its profile."""
    try:
        driver.quit()
    finally:
        shutil.rmtree(getattr(driver, "modrobot_profile", ""), ignore_errors=True)


def wait_for(predicate: Callable[[], Any], timeout: float = 20.0, what: str = "") -> Any:
    """Poll ``predicate`` until it returns something true; fail after ``timeout`` s."""
    end = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what or predicate}")
        time.sleep(0.05)


def open_viewer(driver: Any, viewer: Any, timeout: float = 30.0) -> None:
    """Open the viewer's page, wait until it is connected and its canvas has drawn the
    scene, and close the page's notifications (software WebGL warning)."""
    from selenium.webdriver.common.by import By

    before = set(viewer.server.get_clients())
    driver.get(viewer.url)
    wait_for(lambda: set(viewer.server.get_clients()) - before, timeout, "the page to connect")
    wait_for(lambda: driver.find_elements(By.TAG_NAME, "canvas"), timeout, "the canvas")
    wait_for(lambda: canvas(driver).std() > 5, timeout, "the canvas to draw")
    settled(driver, quiet=1.0, timeout=timeout)  # the robot's meshes arrive after the grid
    for button in driver.find_elements(By.CSS_SELECTOR, ".mantine-Notification-closeButton"):
        button.click()


def canvas(driver: Any) -> np.ndarray:
    """The scene's canvas as drawn now, (height, width, 3) uint8."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    element = driver.find_element(By.TAG_NAME, "canvas")
    image = Image.open(io.BytesIO(element.screenshot_as_png)).convert("RGB")
    return np.asarray(image)


def changed(a: np.ndarray, b: np.ndarray, level: int = 30) -> float:
    """Fraction of the pixels whose colour differs by more than ``level`` (sum of RGB)."""
    if a.shape != b.shape:
        return 1.0
    return float(np.mean(np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > level))


def settled(driver: Any, quiet: float = 0.3, timeout: float = 10.0) -> np.ndarray:
    """The canvas once it stops changing for ``quiet`` seconds."""
    last, since = canvas(driver), time.monotonic()
    end = since + timeout
    while time.monotonic() < end:
        time.sleep(0.1)
        now = canvas(driver)
        if changed(now, last, 0) > 0:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            break
    return last


def row(driver: Any, label: str) -> Any:
    """The page's row of the input labelled ``label`` (its slider, number fields)."""
    from selenium.webdriver.common.by import By

    return driver.find_element(
        By.XPATH,
        f"//label[normalize-space(.)='{label}']"
        "/ancestor::div[contains(@class, 'mantine-Flex-root')][1]",
    )


def redrawn(driver: Any, before: np.ndarray, fraction: float = 0.002, timeout: float = 20.0) -> Any:
    """The settled canvas once more than ``fraction`` of its pixels differ from
    ``before``; fails after ``timeout`` s."""
    wait_for(lambda: changed(canvas(driver), before) > fraction, timeout, "the canvas to change")
    return settled(driver)


def on_canvas(driver: Any, viewer: Any, point: Any) -> np.ndarray:
    """Where a point of the scene [m] appears on the page's canvas, in CSS pixels from its
    top-left corner: projected by the page's camera as viser reports it (OpenCV
    convention: looking along +z, y down; vertical field of view)."""
    import viser.transforms as tf
    from selenium.webdriver.common.by import By

    (client,) = viewer.server.get_clients().values()
    camera = client.camera
    size = driver.find_element(By.TAG_NAME, "canvas").size
    local = tf.SO3(camera.wxyz).as_matrix().T @ (np.asarray(point, float) - camera.position)
    focal = (size["height"] / 2) / np.tan(camera.fov / 2)
    return np.array([size["width"] / 2, size["height"] / 2]) + focal * local[:2] / local[2]


def drag(driver: Any, start: np.ndarray, end: np.ndarray, steps: int = 10) -> None:
    """Press the mouse at ``start`` on the canvas, move it to ``end`` in ``steps``, and
    release it (CSS pixels from the canvas's top-left corner)."""
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    element = driver.find_element(By.TAG_NAME, "canvas")
    centre = np.array([element.size["width"], element.size["height"]]) / 2

    def offset(p: np.ndarray) -> tuple[int, int]:
        x, y = np.round(p - centre).astype(int)
        return int(x), int(y)

    actions = ActionChains(driver).move_to_element_with_offset(element, *offset(start))
    actions.click_and_hold()
    for k in range(1, steps + 1):
        actions.move_to_element_with_offset(element, *offset(start + (end - start) * k / steps))
    actions.release().perform()
