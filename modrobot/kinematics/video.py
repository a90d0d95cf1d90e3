"""Videos of an assembly: MP4 files of a joint path, rendered offscreen and encoded with
imageio and imageio-ffmpeg (the ``video`` extra; the ffmpeg it ships, no display needed).

A joint path is a CSV file of joint values, one row per configuration:

- a header row of joint names is optional; without one, the columns are the joints in
  the assembly's order (:attr:`~modrobot.Assembly.joint_names`);
- with a header, a column ``t`` gives each row's time [s] (increasing): the rows are then
  interpolated linearly to the frame rate; without it, each row is one frame;
- blank lines and lines starting with ``#`` are skipped.

Every frame is drawn by one camera, framed around the robot at every pose of the path, so
that the scene stays still while the robot moves. The file is encoded to a temporary file
in the output's folder, then moved over the output (``os.replace``): a failed encoding
leaves no half-written video behind.
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._files import file_mode, read_bounded
from ..errors import CsvError, FileProblemError, MissingExtraError, VideoError, did_you_mean

if TYPE_CHECKING:
    from ..assembly.assembly import Assembly

FPS = 25.0
"""Default frame rate [frames/s]."""

MAX_FPS = 240.0
"""Highest frame rate accepted [frames/s]."""

MAX_FRAMES = 20_000
"""Most frames one video may have (13 minutes at 25 frames/s)."""

MAX_CSV_BYTES = 20 * 10**6
"""Largest joint-path CSV read [bytes]."""

TIME_COLUMN = "t"
"""Header name of the time column [s]."""


def need_video(what: str) -> None:
    """Raise :class:`MissingExtraError` naming the ``video`` extra when imageio or
    imageio-ffmpeg is not installed (found, not imported)."""
    import importlib.util

    for module in ("imageio", "imageio_ffmpeg"):
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise MissingExtraError("video", module, what)


@dataclass(frozen=True)
class JointPath:
    """Joint values to show one after the other, read from a CSV file.

    Attributes:
        source: The file it was read from.
        q: Joint values, (rows, dof), in the assembly's joint order [rad or m].
        t: Time of each row [s], increasing; ``None``: one row per frame.
    """

    source: str
    q: np.ndarray
    t: np.ndarray | None = None

    def frames(self, fps: float = FPS) -> np.ndarray:
        """The configuration of every frame at ``fps``, (frames, dof): the rows
        themselves without times; with times, the path interpolated linearly at
        ``t[0] + k / fps`` up to ``t[-1]``.

        Raises:
            VideoError: More than :data:`MAX_FRAMES` frames.
        """
        check_fps(fps)
        if self.t is None:
            count = len(self.q)
        else:
            count = math.floor((self.t[-1] - self.t[0]) * fps + 1e-9) + 1
        if count > MAX_FRAMES:
            raise VideoError(
                f"{self.source}: expected at most {MAX_FRAMES} frames, got {count} at "
                f"{fps:g} frames/s (fewer rows, a shorter time or a lower --fps)"
            )
        if self.t is None:
            return self.q
        times = self.t[0] + np.arange(count) / fps
        return np.stack([np.interp(times, self.t, col) for col in self.q.T], axis=1)


def check_fps(fps: float) -> None:
    """Raise :class:`VideoError` unless ``fps`` is a frame rate we encode."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise VideoError(f"fps: expected a frame rate above 0 and at most {MAX_FPS:g}, got {fps}")


def read_joint_path(path: str | Path, joint_names: Sequence[str]) -> JointPath:
    """The joint path in the CSV file ``path`` for an assembly of ``joint_names``.

    Raises:
        InputFileError: The file cannot be read (or is larger than
            :data:`MAX_CSV_BYTES`).
        CsvError: A malformed row or cell: wrong number of columns, not a number, an
            unknown joint name (with the nearest one), times that do not increase.
    """
    source = str(path)
    raw = read_bounded(path, MAX_CSV_BYTES, "joint path (CSV)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise CsvError(
            source, "UTF-8 text", line=line, found=f"byte 0x{raw[e.start]:02x}"
        ) from None
    names = list(joint_names)
    rows = [
        (number, [cell.strip() for cell in cells])
        for number, cells in enumerate(csv.reader(text.splitlines()), start=1)
        if cells and any(c.strip() for c in cells) and not cells[0].lstrip().startswith("#")
    ]
    if not rows:
        raise CsvError(source, f"expected rows of {len(names)} joint values, got no rows")
    columns = list(range(len(names)))  # joint index of each column (-1: the time)
    if all(not _is_number(c) for c in rows[0][1]):
        columns = _header(source, rows[0][0], rows[0][1], names)
        rows = rows[1:]
        if not rows:
            raise CsvError(source, "expected rows of joint values after the header, got none")
    q = np.empty((len(rows), len(names)))
    t = np.empty(len(rows))
    for r, (number, cells) in enumerate(rows):
        if len(cells) != len(columns):
            what = f"{len(columns)} columns" + (
                "" if -1 in columns else f" (one per joint: {', '.join(names)})"
            )
            raise CsvError(
                source,
                what,
                line=number,
                column=min(len(cells), len(columns)) + 1,
                found=f"{len(cells)}",
            )
        for c, (cell, joint) in enumerate(zip(cells, columns, strict=True), start=1):
            value = _number(source, number, c, cell)
            if joint >= 0:
                q[r, joint] = value
                continue
            if r and value <= t[r - 1]:
                raise CsvError(
                    source,
                    f"a time after {t[r - 1]:g} s (times increase from row to row)",
                    line=number,
                    column=c,
                    found=repr(cell),
                )
            t[r] = value
    return JointPath(source, q, t if -1 in columns else None)


def _header(source: str, line: int, cells: list[str], names: list[str]) -> list[int]:
    """The joint index of each header column (-1 for the time column)."""
    valid = [*names, TIME_COLUMN]
    columns: list[int] = []
    for c, cell in enumerate(cells, start=1):
        if cell not in valid:
            raise CsvError(
                source,
                f"a joint name ({', '.join(names)}) or {TIME_COLUMN!r}",
                line=line,
                column=c,
                found=repr(cell),
                hint=_nearest(cell, valid),
            )
        index = -1 if cell == TIME_COLUMN else names.index(cell)
        if index in columns:
            raise CsvError(
                source,
                "each column named once",
                line=line,
                column=c,
                found=f"{cell!r} again (column {columns.index(index) + 1})",
            )
        columns.append(index)
    missing = [n for i, n in enumerate(names) if i not in columns]
    if missing:
        raise CsvError(
            source,
            "a column for every joint",
            line=line,
            column=len(cells) + 1,
            found=f"none for {', '.join(missing)}",
        )
    return columns


def _nearest(cell: str, valid: list[str]) -> str:
    """``"; did you mean 'x'?"``: the closest name, else the one name ``cell`` begins."""
    hint = did_you_mean(cell, valid)
    starting = [v for v in valid if cell and v.startswith(cell)]
    if not hint and len(starting) == 1:
        hint = f"; did you mean {starting[0]!r}?"
    return hint


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _number(source: str, line: int, column: int, cell: str) -> float:
    """The finite number in one cell."""
    if not cell:
        raise CsvError(source, "a number", line=line, column=column, found="an empty cell")
    try:
        value = float(cell)
    except ValueError:
        raise CsvError(source, "a number", line=line, column=column, found=repr(cell)) from None
    if not math.isfinite(value):
        raise CsvError(source, "a finite number", line=line, column=column, found=repr(cell))
    return value


def write_mp4(path: str | Path, frames: Iterable[np.ndarray], fps: float = FPS) -> int:
    """Encode ``frames`` ((height, width, 3) uint8 RGB, even sizes) as an H.264 MP4 at
    ``fps``, written atomically to ``path``; returns the number of frames.

    Raises:
        MissingExtraError: imageio or imageio-ffmpeg is not installed.
        VideoError: ``path`` is there and not a file; no frames; the encoder failed.
        FileProblemError: A file where the output's folder should be.
    """
    need_video("writing an MP4 video")
    check_fps(fps)
    out = Path(path)
    if os.path.lexists(out) and not out.is_file():
        raise VideoError(f"{out}: is there and not a file; expected an MP4 file to (over)write")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise FileProblemError(str(out), "cannot write: its folder is a file") from None
    import imageio.v2 as iio

    fd, name = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp.mp4")
    os.close(fd)
    tmp = Path(name)
    count = 0
    try:
        try:
            writer = iio.get_writer(
                tmp,
                format="FFMPEG",
                mode="I",
                fps=fps,
                codec="libx264",
                pixelformat="yuv420p",
                quality=None,
                macro_block_size=1,
                ffmpeg_log_level="error",
                output_params=["-crf", "18", "-preset", "veryfast", "-movflags", "+faststart"],
            )
            try:
                for frame in frames:
                    _check_frame(out, frame, count)
                    writer.append_data(frame)
                    count += 1
            finally:
                writer.close()
        except (OSError, RuntimeError, ValueError) as e:
            detail = " ".join(str(e).split()) or type(e).__name__
            raise VideoError(f"{out}: the MP4 encoder failed: {detail[:300]}") from None
        if count == 0:
            raise VideoError(f"{out}: expected at least one frame, got none")
        os.chmod(tmp, file_mode())
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return count


def _check_frame(out: Path, frame: np.ndarray, index: int) -> None:
    if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
        raise VideoError(
            f"{out}: frame {index}: expected an (h, w, 3) uint8 image, got {frame.dtype} "
            f"{frame.shape}"
        )
    if frame.shape[0] % 2 or frame.shape[1] % 2:
        raise VideoError(
            f"{out}: expected an even width and height (H.264, yuv420p), got "
            f"{frame.shape[1]}x{frame.shape[0]}"
        )


def render_video(
    asm: Assembly,
    path: str | Path,
    frames: Sequence[Any] | np.ndarray,
    *,
    fps: float = FPS,
    width: int = 640,
    height: int = 480,
    azimuth: float = 135.0,
    elevation: float = -25.0,
    target: Sequence[float] | np.ndarray | None = None,
) -> int:
    """Render ``asm`` at every configuration of ``frames`` and write the MP4 ``path``
    (atomically); returns the number of frames. One camera frames every pose (and the
    target marker, if given, at ``target`` [m]): without a target, the first frame is
    ``render_png(asm, ..., frames[0], frame=frames)``'s picture.

    Raises:
        MissingExtraError: imageio or imageio-ffmpeg is not installed.
        RenderError: No OpenGL context can be created.
        ConfigurationError: A configuration of the wrong size.
        VideoError: An odd width or height, no frames, the encoder failed.
    """
    from .render import RobotRenderer

    need_video("rendering a video")
    check_fps(fps)
    if width % 2 or height % 2:
        raise VideoError(f"video size: expected an even width and height, got {width}x{height}")
    rows = [asm.kinematics()._check(q) for q in frames]
    if not rows:
        raise VideoError(f"{path}: expected at least one configuration, got none")
    renderer = RobotRenderer(asm, width, height, target=target)
    try:
        framing = renderer.framing(rows, [] if target is None else [target])
        images = (
            renderer.image(q, azimuth=azimuth, elevation=elevation, framing=framing) for q in rows
        )
        return write_mp4(path, images, fps)
    finally:
        renderer.close()
