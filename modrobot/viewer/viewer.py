"""The browser viewer of an assembly, on viser: the robot, a slider per joint, a draggable
target that inverse kinematics follows, the workspace cloud, the end-effector readout and,
given a run, its policy playing episodes toward the target.

viser serves its own web client (no network needed) and keeps one scene for every browser
connected: what one page changes, every page shows. Page events arrive on viser's threads;
the viewer's state (``q``, the target) changes under one lock, and the target's solves are
coalesced: while a drag sends positions faster than inverse kinematics solves them, only
the newest is solved.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
import socket
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import MissingExtraError, ViewerError
from .scene import RobotScene

if TYPE_CHECKING:
    import viser

    from ..assembly.assembly import Assembly
    from ..kinematics.ik import IKResult
    from .playback import Playback

HOST = "127.0.0.1"
"""Default address the viewer binds: this machine only."""

PORT = 8080
"""Default port (0: any free port)."""

WORKSPACE_SAMPLES = 5000
"""Configurations sampled for the workspace cloud."""

IK_RESTARTS = 8
"""Restarts of each live solve (a target out of reach settles quickly)."""

TARGET = "/target"
"""Scene node of the draggable target."""

WORKSPACE = "/workspace"
"""Scene node of the workspace cloud."""


class Viewer:
    """A viser server showing ``asm``; starts serving when created.

    Args:
        asm: The assembly to show.
        host: Address to bind (default: this machine only).
        port: Port to bind (0: a free port; see :attr:`url`).
        run: A run folder whose policy can play episodes (imports the learning stack).
        q: Joint values to start at (default: home).
        workspace_samples: Configurations sampled for the workspace cloud.

    Raises:
        MissingExtraError: viser is not installed (the ``viewer`` extra).
        ViewerError: The address cannot be bound, or the run has no task on this robot.
        ConfigurationError: ``q`` has the wrong size or non-finite values.
    """

    def __init__(
        self,
        asm: Assembly,
        *,
        host: str = HOST,
        port: int = PORT,
        run: str | Path | None = None,
        q: Any = None,
        workspace_samples: int = WORKSPACE_SAMPLES,
    ) -> None:
        try:
            import viser
        except ImportError:
            raise MissingExtraError("viewer", "viser", "the browser viewer") from None
        self.asm = asm
        self.kin = asm.kinematics().copy()
        start = asm.home if q is None else self.kin._check(q)  # before serving anything
        self.workspace_samples = workspace_samples
        _check_bindable(host, port)
        self.playback: Playback | None = None
        if run is not None:
            from .playback import Playback

            self.playback = Playback(run, asm)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: see url
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._lock = threading.RLock()
        self._syncing = False  # set while the viewer writes its own inputs
        self._goal: np.ndarray | None = None  # newest target to solve for
        self._solved: np.ndarray | None = None
        self._playing = threading.Event()
        self.last_ik: IKResult | None = None
        self.cloud: viser.PointCloudHandle | None = None
        """The workspace cloud, once sampled."""
        self.updates = 0
        """Poses drawn so far (every slider move, solve or played step draws one)."""
        try:
            self._build_scene()
            self._build_gui()
            start = np.array(start, dtype=float)
            self._show_target(self.kin.position(start))  # the target at the end effector
            self._apply(start)
        except BaseException:
            self.stop()
            raise

    # ----------------------------------------------------------------- what it shows
    @property
    def url(self) -> str:
        """The page's address."""
        host = self.server.get_host()
        shown = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(host, host)
        shown = f"[{shown}]" if ":" in shown else shown  # an IPv6 address
        return f"http://{shown}:{self.server.get_port()}"

    @property
    def q(self) -> np.ndarray:
        """The joint values drawn (assembly order)."""
        return self.robot.q.copy()

    @property
    def target(self) -> np.ndarray:
        """The target's position in the base frame [m]."""
        return np.array(self.target_handle.position, dtype=float)

    def ee_pose(self) -> np.ndarray:
        """The end effector's pose at :attr:`q` in the base frame (4x4)."""
        with self._lock:
            return self.kin.fk(self.robot.q)

    # ----------------------------------------------------------------- what it does
    def set_q(self, q: Any) -> None:
        """Draw the robot at ``q`` (also moves the sliders)."""
        with self._lock:
            self._apply(self.kin._check(q))

    def move_target(self, position: Any, *, solve: bool | None = None) -> IKResult | None:
        """Move the target; when following (the page's checkbox, or ``solve=True``), solve
        inverse kinematics from the current pose and draw the solution.

        Returns:
            The solve's result, or ``None`` when not following.
        """
        p = np.asarray(position, dtype=float).reshape(3)
        with self._lock:
            self._show_target(p)
            follow = self.follow.value if solve is None else solve
            if not follow:
                return None
            self._goal = p
            return self._solve_newest()

    def show_workspace(self, samples: int | None = None) -> int:
        """Sample the end effector's workspace and draw it as a point cloud coloured by
        manipulability (dark: near a singularity); returns the number of points."""
        from ..kinematics.workspace import sample_workspace

        with self._lock:
            kin = self.kin.copy()
        ws = sample_workspace(
            kin, samples=samples or self.workspace_samples, refine_reach=False, seed=0
        )
        m = ws.manipulability
        shade = m / m.max() if m.size and m.max() > 0 else np.zeros(len(m))
        colors = _colormap(shade)
        self.cloud = None  # replaced below (the checkbox's callback leaves it alone)
        cloud = self.server.scene.add_point_cloud(
            WORKSPACE,
            ws.points.astype(np.float32),
            colors,
            point_size=self._size / 250,
            point_shape="circle",
        )
        _set(self.workspace_toggle, True)
        self.cloud = cloud  # last: whoever sees the cloud sees its checkbox on
        return len(ws.points)

    def play(self, task: str | None = None, *, realtime: bool = True) -> float:
        """Play one episode of the run's policy (``task``: default the page's choice) from
        the pose drawn toward the target; returns the final distance [m].

        Raises:
            ViewerError: No run was given, or no such task on this robot.
        """
        if self.playback is None:
            raise ViewerError("no run to play: start the viewer with a run (--run RUN_DIR)")
        name = task or self.task_choice.value
        with self._lock:
            q0, goal = self.robot.q.copy(), self.target
        self._playing.set()
        distance = math.nan
        try:
            for i, step in enumerate(self.playback.episode(name, q0, goal)):
                if not self._playing.is_set():
                    break
                start = time.perf_counter()
                with self._lock:
                    self._apply(step.q)
                distance = step.distance
                self.policy_status.content = (
                    f"{_text(name)}: step {i + 1}, sub-policy {step.subpolicy}, "
                    f"{1000 * distance:.1f} mm from the target"
                )
                if realtime:
                    time.sleep(max(0.0, self.playback.dt - (time.perf_counter() - start)))
        finally:
            self._playing.clear()
        return distance

    def stop(self) -> None:
        """Stop playing and serving."""
        self._playing.clear()
        with contextlib.redirect_stdout(io.StringIO()):  # viser's "Server stopped"
            self.server.stop()
        if self.playback is not None:
            self.playback.close()

    def wait(self) -> None:
        """Serve until interrupted (Ctrl-C raises ``KeyboardInterrupt`` here). The sleeps
        are short: a signal the kernel hands to another of the process's threads (the
        server's) wakes no sleep of this one, and Python runs its handler here only when
        this thread runs again."""
        while True:
            time.sleep(0.2)

    # ----------------------------------------------------------------- internals
    def _apply(self, q: np.ndarray) -> None:
        """Draw ``q``, move the sliders to it and refresh the readout (under the lock)."""
        self.robot.pose(q)
        self._syncing = True
        try:
            for slider, value in zip(self.sliders, q, strict=True):
                if slider.value != float(value):
                    _set(slider, float(value))
        finally:
            self._syncing = False
        self.readout.content = self._readout()
        self.updates += 1

    def _solve_newest(self) -> IKResult | None:
        """Solve for the newest target unless solved already (under the lock)."""
        goal = self._goal
        if goal is None or goal is self._solved:
            return self.last_ik
        result = self.kin.ik(goal, self.robot.q, restarts=IK_RESTARTS)
        self._solved, self.last_ik = goal, result
        self._apply(result.q)
        state = "reached" if result.success else "out of reach: the closest point"
        self.ik_status.content = f"IK: {state} ({1000 * result.residual:.3f} mm off)"
        return result

    def _show_target(self, p: np.ndarray, gizmo: bool = True) -> None:
        """Move the target's gizmo (unless a page moved it there) and its fields."""
        self._syncing = True
        try:
            if gizmo:
                self.target_handle.position = (float(p[0]), float(p[1]), float(p[2]))
            _set(self.target_input, tuple(round(float(v), 6) for v in p))
        finally:
            self._syncing = False

    def _readout(self) -> str:
        pose = self.kin.fk(self.robot.q)
        x, y, z = pose[:3, 3]
        roll, pitch, yaw = np.degrees(pin.rpy.matrixToRpy(pose[:3, :3]))
        distance = np.linalg.norm(pose[:3, 3] - self.target)
        return (
            f"**{_text(self.kin.ee_frames[0])}** in {_text(self.kin.base_frame)}\n\n"
            f"position [m]: {x:.4f}, {y:.4f}, {z:.4f}\n\n"
            f"roll, pitch, yaw [deg]: {roll:.2f}, {pitch:.2f}, {yaw:.2f}\n\n"
            f"to the target: {1000 * distance:.3f} mm"
        )

    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        self.robot = RobotScene(self.server, self.asm)
        centre, radius, size = _extent(self.kin, self.robot.q)
        self._size = size
        cell = 10 ** math.floor(math.log10(size))  # cells of 10 cm for a robot of 20 cm to 2 m
        scene.add_grid(
            "/floor", width=3 * size, height=3 * size, cell_size=cell, section_size=5 * cell
        )
        camera = self.server.initial_camera
        camera.look_at = tuple(centre)
        view = np.array([1.0, -1.3, 0.8]) / np.linalg.norm([1.0, -1.3, 0.8])
        camera.position = tuple(centre + 3.0 * radius * view)
        home_ee = self.kin.position(self.robot.q)
        self.target_handle = scene.add_transform_controls(
            TARGET, scale=max(size / 4, 0.05), disable_rotations=True, position=tuple(home_ee)
        )
        scene.add_icosphere(f"{TARGET}/ball", radius=size / 60, color=(230, 120, 20))

        @self.target_handle.on_update
        def _(_: Any) -> None:
            if self._syncing:
                return
            with self._lock:
                p = np.array(self.target_handle.position, dtype=float)
                if not np.isfinite(p).all():  # a page can send any number
                    self._show_target(np.asarray(self.target_input.value, dtype=float))
                    return
                self._show_target(p, gizmo=False)
                if self.follow.value:
                    self._goal = p
            self._solve_when_free()

    def _solve_when_free(self) -> None:
        with self._lock:
            self._solve_newest()

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown(f"**{_text(self.asm.name)}**: {self.asm.dof} joints")
        self.sliders = []
        with gui.add_folder("Joints"):
            for i, name in enumerate(self.kin.joint_names):
                low, high = _slider_range(self.kin.lower[i], self.kin.upper[i])
                slider = gui.add_slider(
                    name,
                    min=low,
                    max=high,
                    step=(high - low) / 1000,
                    initial_value=float(np.clip(self.robot.q[i], low, high)),
                )
                slider.on_update(self._slider_moved(i))
                self.sliders.append(slider)
        with gui.add_folder("Target"):
            self.follow = gui.add_checkbox("Follow with IK", True)
            self.target_input = gui.add_vector3("Target [m]", self.target.round(6), step=1e-3)
            self.ik_status = gui.add_markdown("IK: drag the target, or type its position")

            @self.target_input.on_update
            def _(_: Any) -> None:
                if self._syncing:
                    return
                typed = np.asarray(self.target_input.value, dtype=float)
                if np.isfinite(typed).all():
                    self.move_target(typed)
                else:  # NaN or infinity from a page: the field back to the target
                    with self._lock:
                        self._show_target(self.target, gizmo=False)

        with gui.add_folder("End effector"):
            self.readout = gui.add_markdown("")
        with gui.add_folder("Workspace"):
            button = gui.add_button("Sample the workspace")
            self.workspace_toggle = gui.add_checkbox("Show the workspace", False)

            @button.on_click
            def _(_: Any) -> None:
                self.show_workspace()

            @self.workspace_toggle.on_update
            def _(_: Any) -> None:
                if self.cloud is not None:
                    self.cloud.visible = self.workspace_toggle.value

        if self.playback is not None:
            with gui.add_folder("Policy"):
                tasks = self.playback.tasks
                self.task_choice = gui.add_dropdown("Task", tasks, initial_value=tasks[0])
                play = gui.add_button("Play an episode")
                stop = gui.add_button("Stop")
                trained = gui.add_button("Target: the task's own")
                self.policy_status = gui.add_markdown("from the pose drawn, toward the target")

                @play.on_click
                def _(_: Any) -> None:
                    if not self._playing.is_set():
                        self.play()

                @stop.on_click
                def _(_: Any) -> None:
                    self._playing.clear()

                @trained.on_click
                def _(_: Any) -> None:
                    assert self.playback is not None
                    self.move_target(self.playback.target_of(self.task_choice.value), solve=False)

    def _slider_moved(self, index: int) -> Any:
        def moved(_: Any) -> None:
            if self._syncing:
                return
            with self._lock:
                slider, q = self.sliders[index], self.robot.q.copy()
                value = float(slider.value)
                if math.isfinite(value):  # a page can send any number: kept in the range
                    q[index] = min(max(value, slider.min), slider.max)
                self._apply(q)  # the slider back to the value drawn

        return moved


def _slider_range(low: float, high: float) -> tuple[float, float]:
    """A slider's range for a joint's limits (a continuous joint: one turn)."""
    low = -math.pi if not np.isfinite(low) else float(low)
    high = math.pi if not np.isfinite(high) else float(high)
    return low, high


def _extent(kin: Any, q: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Centre and radius [m] of the box around the robot's frames at ``q`` and the floor
    below them, and the robot's reach (the farthest frame from the base) [m]."""
    pin.framesForwardKinematics(kin.model, kin.data, kin.to_pinocchio(q))
    points = np.array([f.translation for f in kin.data.oMf] + [np.zeros(3)])
    low, high = points.min(axis=0), points.max(axis=0)
    low[2] = min(low[2], 0.0)
    reach = max(float(np.max(np.linalg.norm(points, axis=1))), 0.2)
    return (low + high) / 2, max(float(np.linalg.norm(high - low)) / 2, 0.1), reach


def _colormap(shade: np.ndarray) -> np.ndarray:
    """RGB (uint8) from dark blue (0) to yellow (1)."""
    low, high = np.array([40.0, 30.0, 110.0]), np.array([250.0, 220.0, 40.0])
    rgb = low + np.clip(shade, 0.0, 1.0)[:, None] * (high - low)
    return np.asarray(rgb, dtype=np.uint8)


_MARKUP = re.compile(r"([\\`*_{}\[\]()#+\-.!<>&|~$])")
"""Characters markdown or HTML would read as markup."""


def _text(name: str) -> str:
    """``name`` escaped for viser's markdown: shown as written (a task name from a run
    folder, which may come from elsewhere, is never an image, a link or an element)."""
    return _MARKUP.sub(r"\\\1", name)


def _set(handle: Any, value: Any) -> None:
    """Set a GUI input's value as the page would (its callbacks run); viser's setter
    takes more types than its getter returns, which mypy reads as read-only."""
    handle.value = value


def _check_bindable(host: str, port: int) -> None:
    """Raise :class:`ViewerError` unless ``host:port`` can be bound (viser would wait
    forever on an address it cannot bind, and move silently to the next port)."""
    if not 0 <= port <= 65535:
        raise ViewerError(f"--port: expected a port from 0 to 65535, got {port}")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as e:
        raise ViewerError(f"--host {host}: not an address of this machine ({e})") from None
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(address)
        except OSError as e:
            what = "in use" if e.errno == 98 else (e.strerror or str(e))
            raise ViewerError(
                f"--host {host} --port {port}: cannot listen there ({what}); expected a free "
                "port on an address of this machine (--port 0 picks a free port)"
            ) from None
