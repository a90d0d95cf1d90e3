"""Frame update rate of the browser viewer (``modrobot view --web``) while a slider moves,
on the 7 DoF HEBI T-series arm (``examples/hebi/t_series_7dof.yaml``); goal: 30 updates/s.

With one page connected (a websocket client speaking viser's wire format, decoding every
message as the browser does), one joint's slider sweeps back and forth as fast as the
viewer takes it, each new value handed to the viewer as a page's slider event is (its
callback: the robot's frames moved, the sliders and the end-effector readout updated).
Measured in the same run:

- ``viewer``: poses the viewer draws per second (slider events handled);
- ``ViserUrdf``: the same sweep through viser's own URDF helper alone
  (``viser.extras.ViserUrdf.update_cfg``, which moves every joint frame, fixed ones too),
  the raw library the viewer's scene replaces; the ratio is the viewer's speed-up;
- ``delivered``: new poses of the moved link the page receives per second (viser sends
  windows of messages at up to 60 per second; poses within one window are coalesced);
- with ``--browser``: headless Chromium on the page, the slider moved through the page
  (keyboard events on its thumb): slider events the viewer handles per second, and
  frames the page draws per second (software WebGL here: no GPU).

Sweeps of the viewer and of ``ViserUrdf`` alternate (``--rounds``, ``--seconds`` each): the
machine's load affects both alike; the medians are printed.

Run: ``python benchmarks/bench_viewer.py [--seconds 1] [--rounds 5] [--browser]``.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import os
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # tests.viewer.chromium
from _report import machine

from modrobot import Assembly
from modrobot.viewer import Viewer
from modrobot.viewer.viewer import _set

ROOT = Path(__file__).resolve().parent.parent
ARM = ROOT / "examples" / "hebi" / "t_series_7dof.yaml"
JOINT = 1  # the shoulder: it carries most of the arm


class PageStandIn:
    """A websocket client of the viewer: receives and decodes every message window, and
    counts the orientations received for one scene node."""

    def __init__(self, url: str) -> None:
        self.url = url.replace("http://", "ws://")
        self.node = ""
        self.poses = 0
        self.windows = 0
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()
        self._ready.wait(10)

    async def _run(self) -> None:
        import msgspec
        import viser
        import websockets
        import zstandard

        protocol = f"viser-v{viser.__version__}"
        async with websockets.connect(self.url, subprotocols=[protocol], max_size=None) as ws:
            self._ready.set()
            unzip = zstandard.ZstdDecompressor()
            while not self._stop.is_set():
                try:
                    raw = await asyncio.wait_for(ws.recv(), 0.2)
                except asyncio.TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                size = int.from_bytes(raw[:8], "little")
                packed = int.from_bytes(raw[8:16], "little")
                inner = msgspec.msgpack.decode(
                    unzip.decompress(raw[16 : 16 + packed], max_output_size=size)
                )
                self.windows += 1
                for message in inner["messages"]:
                    kind, name = message.get("type"), message.get("name")
                    if kind == "SetOrientationMessage" and name == self.node:
                        self.poses += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


def sweep(step: Any, seconds: float) -> float:
    """Calls of ``step(value)`` per second, the value sweeping +-0.8 rad."""
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        step(0.8 * np.sin(count / 25.0))
        count += 1
    return count / elapsed


def moved_node(viewer: Viewer) -> str:
    """The scene node of the link the swept joint carries."""
    joint = viewer.robot.urdf.joint_map[viewer.asm.joint_names[JOINT]]
    for j, frame in viewer.robot._moving:
        if j.name == joint.name:
            return str(frame.name)
    raise LookupError(joint.name)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="length of each sweep")
    parser.add_argument("--rounds", type=int, default=5, help="sweeps of each, alternated")
    parser.add_argument("--browser", action="store_true", help="also in headless Chromium")
    args = parser.parse_args()
    asm = Assembly.from_yaml(ARM)
    viewer = Viewer(asm, port=0)
    rows: list[tuple[str, float, str]] = []
    try:
        page = PageStandIn(viewer.url)
        time.sleep(1.0)  # the scene's first messages
        page.node = moved_node(viewer)
        slider = viewer.sliders[JOINT]
        raw_step, raw_frame = viser_urdf_sweep(viewer)
        drawn, delivered, raw = [], [], []
        for _ in range(args.rounds):  # alternated: the machine's load affects both alike
            page.poses = 0
            drawn.append(sweep(lambda value: _set(slider, value), args.seconds))
            time.sleep(0.1)  # the last window
            delivered.append(page.poses / args.seconds)
            raw.append(sweep(raw_step, args.seconds))
        raw_frame.remove()  # and the helper's frames and meshes under it
        rate = statistics.median(drawn)
        rows.append(("viewer: slider events drawn", rate, "updates/s"))
        rows.append(
            (
                "delivered to the page: new poses of the moved link",
                statistics.median(delivered),
                "poses/s",
            )
        )
        rows.append(
            ("ViserUrdf.update_cfg alone (viser's helper)", statistics.median(raw), "updates/s")
        )
        rows.append(("viewer / ViserUrdf", rate / statistics.median(raw), "x"))
        page.close()
        if args.browser:
            rows += browser_rates(viewer, 3 * args.seconds)
    finally:
        viewer.stop()
    print(
        f"bench_viewer: {asm.name} ({asm.dof} DoF), medians of {args.rounds} sweeps of "
        f"{args.seconds:g} s; {machine()}, load average {os.getloadavg()[0]:.1f}"
    )
    width = max(len(r[0]) for r in rows)
    for name, value, unit in rows:
        print(f"  {name:<{width}}  {value:8.1f} {unit}")
    goal = "met" if rows[0][1] >= 30 and rows[1][1] >= 30 else "NOT met"
    print(f"  goal >= 30 updates/s drawn and delivered: {goal}")


def viser_urdf_sweep(viewer: Viewer) -> tuple[Any, Any]:
    """A sweep step through viser's ViserUrdf, drawn in the same server (hidden), and the
    scene frame it is drawn under."""
    import yourdfpy
    from viser.extras import ViserUrdf

    urdf = yourdfpy.URDF.load(io.StringIO(viewer.asm.to_urdf()), build_scene_graph=True)
    frame = viewer.server.scene.add_frame("/raw", show_axes=False, visible=False)
    helper = ViserUrdf(viewer.server, urdf, root_node_name="/raw")
    order = [list(viewer.asm.joint_names).index(str(n)) for n in urdf.actuated_joint_names]
    q = np.zeros(viewer.asm.dof)

    def step(value: float) -> None:
        q[JOINT] = value
        helper.update_cfg(q[order])

    return step, frame


def browser_rates(viewer: Viewer, seconds: float) -> list[tuple[str, float, str]]:
    """Slider events handled and frames drawn per second with the slider moved through
    headless Chromium's page."""
    from tests.viewer.chromium import (
        BrowserUnavailable,
        open_viewer,
        quit_browser,
        row,
        start_browser,
    )

    try:
        driver = start_browser(1000, 700)
    except BrowserUnavailable as e:
        print(f"(browser skipped: {e})")
        return []
    try:
        open_viewer(driver, viewer)
        thumb = row(driver, viewer.asm.joint_names[JOINT]).find_element(
            "css selector", "[role=slider]"
        )
        before = viewer.updates
        start = time.perf_counter()
        frames = driver.execute_async_script(
            """
            const [thumb, ms, done] = arguments;
            let frames = 0, n = 0, key = "ArrowRight";
            const end = performance.now() + ms;
            function frame() {
              frames++;
              if (performance.now() > end) { done(frames); return; }
              if (n++ % 100 === 99) key = key === "ArrowRight" ? "ArrowLeft" : "ArrowRight";
              thumb.dispatchEvent(new KeyboardEvent("keydown", {key, bubbles: true}));
              requestAnimationFrame(frame);
            }
            requestAnimationFrame(frame);
            """,
            thumb,
            1000 * seconds,
        )
        elapsed = time.perf_counter() - start
        handled = (viewer.updates - before) / elapsed
    finally:
        quit_browser(driver)
    return [
        ("browser: slider events handled (moved through the page)", handled, "updates/s"),
        ("browser: frames the page drew (software WebGL)", frames / seconds, "frames/s"),
    ]


if __name__ == "__main__":
    main()
