"""Pictures of an assembly with MuJoCo's offscreen renderer, and its interactive viewer.

The robot is drawn in its scene (floor, light, sky) at a configuration ``q``, by a free
camera framed automatically around the robot's visual geometry at that configuration.

MuJoCo picks its OpenGL backend when it is imported (``MUJOCO_GL``); this module creates
its own context instead, when it renders: ``MUJOCO_GL=egl`` (the default without a
display) or ``osmesa`` for headless machines, GLFW where a display exists. Without a
working OpenGL, rendering raises :class:`RenderError` saying what to install.
"""

from __future__ import annotations

import math
import os
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from .._files import write_atomic
from ..assembly.outputs.scene import ROBOT_FILE, TARGET, scene_xml
from ..errors import RenderError

if TYPE_CHECKING:
    from ..assembly.assembly import Assembly

WIDTH, HEIGHT = 800, 600
"""Default image size [pixels]."""

ROBOT_GROUPS = (2,)
"""Geom groups drawn for the robot: its visual geometry (collision geometry is group 3)."""

TARGET_GROUP = 1
"""Geom group of the scene's target marker (its sphere; drawn when a target is given)."""

FRAMING_POSES = 64
"""Most configurations of a path that :meth:`RobotRenderer.framing` poses the robot at."""

_CONTEXTS: dict[str, Any] = {}

_EXTRA_TYPES = {"box": 6, "sphere": 2, "cylinder": 5}
"""MuJoCo geom types (``mjtGeom``) of :class:`ExtraGeom` shapes."""


@dataclass(frozen=True)
class ExtraGeom:
    """A solid drawn in every picture of a renderer (an obstacle, say), not part of the
    model: it neither moves nor collides.

    Attributes:
        shape: ``box`` (size: full extents), ``sphere`` (radius,) or ``cylinder`` (radius,
            length along its z axis) [m].
        size: Its sizes [m].
        pose: Pose of its centre in the scene, 4x4.
        rgba: Colour and opacity.
    """

    shape: str
    size: tuple[float, ...]
    pose: np.ndarray
    rgba: tuple[float, float, float, float] = (0.8, 0.3, 0.25, 0.85)

    def __post_init__(self) -> None:
        if self.shape not in _EXTRA_TYPES:
            raise RenderError(f"extra geom: expected box, sphere or cylinder, got {self.shape!r}")
        wanted = {"box": 3, "sphere": 1, "cylinder": 2}[self.shape]
        if len(self.size) != wanted:
            raise RenderError(
                f"extra geom: a {self.shape} has {wanted} size(s), got {len(self.size)}"
            )

    @property
    def half_size(self) -> np.ndarray:
        """MuJoCo's size of the geom: half extents, radius, radius and half length [m]."""
        d = [float(v) for v in self.size]
        if self.shape == "box":
            return np.array([v / 2 for v in d])
        if self.shape == "sphere":
            return np.array([d[0]] * 3)
        return np.array([d[0], d[1] / 2, 0.0])

    @property
    def radius(self) -> float:
        """Radius of a sphere around it [m] (for framing)."""
        return float(np.linalg.norm(self.half_size[: 2 if self.shape == "cylinder" else 3]))


def gl_backend() -> str:
    """The OpenGL backend to render with: ``$MUJOCO_GL``, else GLFW where a display
    exists and EGL otherwise."""
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    return "glfw" if has_display() else "egl"


def has_display() -> bool:
    """Whether an X11 or Wayland display is available."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _gl_context(backend: str) -> Any:
    """A current OpenGL context of ``backend`` (created once per process)."""
    ctx = _CONTEXTS.get(backend)
    if ctx is not None:
        ctx.make_current()
        return ctx
    hint = (
        "install Debian's libegl1, libegl-mesa0 and libgl1-mesa-dri and set MUJOCO_GL=egl "
        "(or MUJOCO_GL=osmesa with libosmesa6)"
    )
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend in ("glfw", "glx", "1", "on", "true", "enable", "enabled"):
            from mujoco.glfw import GLContext
        else:
            raise RenderError(
                f"MUJOCO_GL={backend!r} is not an OpenGL backend for rendering; use egl, "
                "osmesa or glfw",
                backend,
            )
        ctx = _quiet_on_delete(GLContext)(64, 64)
        ctx.make_current()
    except RenderError:
        raise
    except Exception as e:  # ImportError, RuntimeError, GLError, ctypes errors...
        detail = " ".join(str(e).split()) or type(e).__name__
        raise RenderError(
            f"no OpenGL context for offscreen rendering (MUJOCO_GL={backend}): "
            f"{detail[:200]}; {hint}",
            backend,
        ) from None
    _CONTEXTS[backend] = ctx
    return ctx


def _quiet_on_delete(cls: type) -> type:
    """``cls`` whose finalizer never raises: MuJoCo's OSMesa context frees itself in
    ``__del__`` even when its ``__init__`` failed (no ``libOSMesa``), or at exit when
    PyOpenGL is half torn down, and Python prints "Exception ignored in ..." with a
    traceback. The error, if any, was already reported."""

    def finalize(self: Any) -> None:
        try:  # noqa: SIM105 (not contextlib.suppress: at exit, module globals may be None)
            cls.__del__(self)  # type: ignore[attr-defined]
        except Exception:
            pass

    return type(cls.__name__, (cls,), {"__del__": finalize} if hasattr(cls, "__del__") else {})


class RobotRenderer:
    """Renders one assembly in its scene; keeps the MuJoCo model and render contexts.

    The shadow map is about twice the image's size (a power of two from 1024 to 4096
    pixels): MuJoCo's default of 4096 took most of a small picture's time with a software
    OpenGL.

    Args:
        asm: The assembly.
        width: Image width [pixels].
        height: Image height [pixels].
        target: Position of the target marker in the scene [m] (default: no marker).

    Raises:
        RenderError: No OpenGL context can be created.
    """

    def __init__(
        self,
        asm: Assembly,
        width: int = WIDTH,
        height: int = HEIGHT,
        *,
        target: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if not (16 <= width <= 8192 and 16 <= height <= 8192):
            raise RenderError(f"image size: expected 16 to 8192 pixels, got {width}x{height}")
        self.asm = asm
        self.width, self.height = int(width), int(height)
        self.model = scene_model(asm, target=target is not None)
        self.model.vis.global_.offwidth = self.width
        self.model.vis.global_.offheight = self.height
        self.model.vis.quality.shadowsize = shadow_size(self.width, self.height)
        self.data = mujoco.MjData(self.model)
        self.target = None if target is None else np.asarray(target, dtype=float).reshape(3)
        if self.target is not None:
            self.data.mocap_pos[self.model.body(TARGET).mocapid[0]] = self.target
        self._qadr = [self.model.jnt_qposadr[self.model.joint(name).id] for name in asm.joint_names]
        self.backend = gl_backend()
        self._gl = _gl_context(self.backend)
        self._context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(self.model, maxgeom=10000)
        self._robot_geoms = np.isin(self.model.geom_group, ROBOT_GROUPS)
        self.extras: list[ExtraGeom] = []
        """Solids drawn in every picture besides the scene (:class:`ExtraGeom`)."""

    def pose(self, q: Any = None) -> None:
        """Put the robot at ``q`` (default: home) and update the kinematics."""
        q = self.asm.home if q is None else self.asm.kinematics()._check(q)
        self.data.qpos[:] = 0.0
        self.data.qpos[self._qadr] = q
        mujoco.mj_forward(self.model, self.data)

    def extent(self) -> tuple[np.ndarray, float]:
        """Centre [m] and radius [m] of the box around the robot's visual geometry."""
        box = self._box()
        if box is None:
            return np.zeros(3), 0.3
        return _sphere(*box)

    def framing(self, poses: Sequence[Any], points: Sequence[Any] = ()) -> tuple[np.ndarray, float]:
        """Centre [m] and radius [m] of the box around the robot's visual geometry at every
        configuration of ``poses`` (at most :data:`FRAMING_POSES` of them, evenly spaced,
        the first and last included) and around ``points`` [m]; the robot is left at the
        first pose."""
        rows = list(poses)
        if len(rows) > FRAMING_POSES:
            picks = np.linspace(0, len(rows) - 1, FRAMING_POSES).round().astype(int)
            rows = [rows[i] for i in picks]
        boxes = []
        for q in reversed(rows):  # the first pose last: the robot stays there
            self.pose(q)
            box = self._box()
            if box is not None:
                boxes.append(box)
        lows = [b[0] for b in boxes] + [np.asarray(p, dtype=float) for p in points]
        highs = [b[1] for b in boxes] + [np.asarray(p, dtype=float) for p in points]
        if not lows:
            return np.zeros(3), 0.3
        return _sphere(np.min(lows, axis=0), np.max(highs, axis=0))

    def _box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Lowest and highest corner [m] of the box around the robot's visual geometry at
        its current pose (``None``: no visual geometry)."""
        m, d = self.model, self.data
        ids = np.flatnonzero(self._robot_geoms)
        if len(ids) == 0:
            return None
        corners = np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float
        )
        lows, highs = [], []
        for g in ids:
            centre, half = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
            local = centre + corners * half
            world = d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T
            lows.append(world.min(axis=0))
            highs.append(world.max(axis=0))
        return np.min(lows, axis=0), np.max(highs, axis=0)

    def camera(
        self,
        azimuth: float = 135.0,
        elevation: float = -25.0,
        *,
        framing: tuple[np.ndarray, float] | None = None,
    ) -> mujoco.MjvCamera:
        """A free camera looking at the robot from ``azimuth`` and ``elevation`` [deg],
        far enough that the robot's bounding sphere fits the image (or the sphere
        ``framing``, centre and radius [m], from :meth:`framing`: one camera for a whole
        path)."""
        centre, radius = self.extent() if framing is None else framing
        fovy = math.radians(float(self.model.vis.global_.fovy))
        aspect = self.width / self.height
        half = min(fovy / 2, math.atan(math.tan(fovy / 2) * aspect))
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = centre
        cam.distance = 1.08 * radius / math.sin(half)
        cam.azimuth = azimuth
        cam.elevation = elevation
        return cam

    def image(
        self,
        q: Any = None,
        *,
        azimuth: float = 135.0,
        elevation: float = -25.0,
        robot: bool = True,
        framing: tuple[np.ndarray, float] | None = None,
    ) -> np.ndarray:
        """The picture at ``q`` as an (height, width, 3) array of 8-bit RGB.

        Args:
            q: Joint configuration (default: home).
            azimuth: Camera azimuth [deg].
            elevation: Camera elevation [deg] (negative: from above).
            robot: Draw the robot (``False``: the scene alone, same camera).
            framing: The sphere to frame, centre and radius [m] (:meth:`framing`; default:
                the robot at ``q``).
        """
        return self._render(q, azimuth, elevation, robot, segment=False, framing=framing)

    def geom_ids(
        self, q: Any = None, *, azimuth: float = 135.0, elevation: float = -25.0
    ) -> np.ndarray:
        """Which geom each pixel of the picture at ``q`` shows: an (height, width) array of
        MuJoCo geom ids, -1 where none (the sky)."""
        rgb = self._render(q, azimuth, elevation, True, segment=True).astype(np.int64)
        seg = rgb[..., 0] + rgb[..., 1] * 256 + rgb[..., 2] * 65536 - 1
        out = np.full(seg.shape, -1, dtype=np.int64)
        for k in np.unique(seg[seg >= 0]):
            geom = self._scene.geoms[int(k)]
            if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                out[seg == k] = geom.objid
        return out

    def _render(
        self,
        q: Any,
        azimuth: float,
        elevation: float,
        robot: bool,
        segment: bool,
        framing: tuple[np.ndarray, float] | None = None,
    ) -> np.ndarray:
        self.pose(q)
        cam = self.camera(azimuth, elevation, framing=framing)
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = 0
        opt.geomgroup[0] = 1  # floor
        opt.geomgroup[TARGET_GROUP] = self.target is not None
        for g in ROBOT_GROUPS:
            opt.geomgroup[g] = 1 if robot else 0
        self._gl.make_current()
        # this renderer's framebuffer: another renderer's (same OpenGL context) may be bound
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        mujoco.mjv_updateScene(
            self.model, self.data, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        for extra in self.extras:
            if self._scene.ngeom >= self._scene.maxgeom:
                break
            geom = self._scene.geoms[self._scene.ngeom]
            pose = np.asarray(extra.pose, dtype=float).reshape(4, 4)
            mujoco.mjv_initGeom(
                geom,
                _EXTRA_TYPES[extra.shape],
                extra.half_size,
                pose[:3, 3],
                pose[:3, :3].reshape(9),
                np.asarray(extra.rgba, dtype=np.float32),
            )
            self._scene.ngeom += 1
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segment
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segment
        rect = mujoco.MjrRect(0, 0, self.width, self.height)
        mujoco.mjr_render(rect, self._scene, self._context)
        rgb = np.empty((self.height, self.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, self._context)
        return np.ascontiguousarray(rgb[::-1])

    @property
    def robot_geoms(self) -> np.ndarray:
        """Ids of the geoms drawn for the robot."""
        return np.flatnonzero(self._robot_geoms)

    def close(self) -> None:
        """Free the MuJoCo render context (the OpenGL context is shared and kept)."""
        self._context.free()


def scene_model(asm: Assembly, *, target: bool = False) -> mujoco.MjModel:
    """The compiled scene of ``asm`` (robot, floor, light); the target marker hidden,
    unless ``target``."""
    robot_xml = asm.to_mjcf()
    home = asm.kinematics().position(asm.home)
    text = scene_xml(asm.name, (home / 2).tolist(), 1.0, home)
    model = mujoco.MjModel.from_xml_string(text, assets={ROBOT_FILE: robot_xml.encode()})
    if not target:  # no target marker in pictures: neither its sphere nor its site's dot
        model.geom_rgba[model.geom(TARGET).id, 3] = 0.0
        model.site_rgba[model.site(TARGET).id, 3] = 0.0
    return model


def shadow_size(width: int, height: int) -> int:
    """Side of the shadow map [pixels] for an image: the power of two at least twice its
    larger side, from 1024 to 4096."""
    side = 1024
    while side < 2 * max(width, height) and side < 4096:
        side *= 2
    return side


def _sphere(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius [m] of the sphere through the corners of a box (at least 5 cm)."""
    return (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 0.05)


def encode_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an (height, width, 3) uint8 RGB image (no dependency beyond zlib)."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (h, w, 3) uint8 array, got {rgb.dtype} {rgb.shape}")
    h, w, _ = rgb.shape
    rows = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, w * 3)], axis=1)

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + chunk(b"IEND", b"")
    )


def render_png(
    asm: Assembly,
    path: str | Path,
    q: Any = None,
    *,
    width: int = WIDTH,
    height: int = HEIGHT,
    azimuth: float = 135.0,
    elevation: float = -25.0,
    frame: Sequence[Any] | None = None,
) -> Path:
    """Render ``asm`` at ``q`` and write the picture to ``path`` (PNG, atomically).

    Args:
        frame: Configurations the camera frames (as a video of them does,
            :func:`modrobot.kinematics.video.render_video`); default: ``q`` alone.

    Raises:
        RenderError: No OpenGL context can be created (the message says what to install).
        ConfigurationError: ``q`` has the wrong size.
    """
    renderer = RobotRenderer(asm, width, height)
    try:
        framing = None if frame is None else renderer.framing(frame)
        rgb = renderer.image(q, azimuth=azimuth, elevation=elevation, framing=framing)
    finally:
        renderer.close()
    path = Path(path)
    write_atomic(path, encode_png(rgb))
    return path


def view(asm: Assembly, q: Any = None) -> None:
    """Open MuJoCo's interactive viewer on the robot's scene (blocks until closed).

    Raises:
        RenderError: No display; use :func:`render_png` instead.
    """
    if not has_display():
        raise RenderError(
            "no display for the interactive viewer ($DISPLAY and $WAYLAND_DISPLAY are "
            "unset); use 'modrobot render SPEC -o robot.png' for a picture instead"
        )
    import mujoco.viewer

    model = scene_model(asm)
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(name).id] for name in asm.joint_names]
    data.qpos[qadr] = asm.home if q is None else asm.kinematics()._check(q)
    data.ctrl[:] = data.qpos[qadr]
    try:
        mujoco.viewer.launch(model, data)
    except Exception as e:  # GLFW cannot open a window
        detail = " ".join(str(e).split()) or type(e).__name__
        raise RenderError(
            f"the interactive viewer cannot open a window: {detail[:200]}; use "
            "'modrobot render SPEC -o robot.png' for a picture instead"
        ) from None
