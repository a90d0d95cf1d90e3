"""Videos: joint paths read from CSV with errors that point at the cell, MP4 files that
decode to the frames, sizes and rate asked for, written atomically, headless."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.cli import main
from modrobot.errors import CsvError, FileTooLargeError, MissingExtraError, VideoError
from modrobot.kinematics import video
from modrobot.kinematics.render import RobotRenderer, render_png
from modrobot.kinematics.video import read_joint_path, render_video, write_mp4
from tests.conftest import EXAMPLES

iio = pytest.importorskip("imageio.v2", reason="the video extra (imageio) is not installed")
pytest.importorskip("imageio_ffmpeg", reason="the video extra (imageio-ffmpeg) is not installed")

JOINTS = ("j1_joint", "j2_joint", "j3_joint", "j4_joint")
"""The 4 DoF SCARA's joints."""


@pytest.fixture(autouse=True)
def _egl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Render headless through EGL (read when a context is created, not at import)."""
    monkeypatch.setenv("MUJOCO_GL", "egl")


def _csv(tmp_path: Path, text: str, name: str = "path.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _decode(path: Path) -> tuple[list[np.ndarray], dict]:
    reader = iio.get_reader(path)
    try:
        return list(reader.iter_data()), reader.get_meta_data()
    finally:
        reader.close()


# ------------------------------------------------------------------ joint paths (CSV)
def test_rows_without_header_are_the_joints_in_order(tmp_path: Path) -> None:
    """Without a header, each row is one frame, its columns the joints in order; blank
    and comment lines are skipped."""
    path = _csv(tmp_path, "# a comment\n0, 0.1, 0.02, 0.3\n\n1,1.1,0.04,1.3\n")
    jp = read_joint_path(path, JOINTS)
    assert jp.t is None
    assert np.array_equal(jp.q, [[0, 0.1, 0.02, 0.3], [1, 1.1, 0.04, 1.3]])
    assert np.array_equal(jp.frames(7.0), jp.q)


def test_a_header_names_the_joints_in_any_order_and_times_are_interpolated(
    tmp_path: Path,
) -> None:
    """A header maps columns to joints by name; a ``t`` column is resampled at the frame
    rate, linearly, from the first time to the last."""
    text = "j4_joint,t,j2_joint,j1_joint,j3_joint\n4,0,2,1,0.03\n8,0.5,4,2,0.06\n"
    jp = read_joint_path(_csv(tmp_path, text), JOINTS)
    assert np.array_equal(jp.t, [0, 0.5])
    frames = jp.frames(10.0)
    assert frames.shape == (6, 4)  # t = 0, 0.1, ..., 0.5
    assert np.allclose(frames[0], [1, 2, 0.03, 4]) and np.allclose(frames[-1], [2, 4, 0.06, 8])
    assert np.allclose(frames[2], [1.4, 2.8, 0.042, 5.6])


@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        ("0,0,0,0\n0,0,0\n", ":2:4:", "expected 4 columns (one per joint: j1_joint"),
        ("0,0,0,0\n0,0,0,0,0\n", ":2:5:", "got 5"),
        ("0,0,0,0\n0,x,0,0\n", ":2:2:", "expected a number, got 'x'"),
        ("0,0,,0\n", ":1:3:", "expected a number, got an empty cell"),
        ("0,0,nan,0\n", ":1:3:", "expected a finite number, got 'nan'"),
        ("t,j1_joint,j2_jiont,j3_joint,j4_joint\n0,0,0,0,0\n", ":1:3:", "did you mean 'j2_joint'?"),
        ("j1,j2_joint,j3_joint,j4_joint\n0,0,0,0\n", ":1:1:", "did you mean 'j1_joint'?"),
        ("j1_joint,j1_joint,j3_joint,j4_joint\n", ":1:2:", "got 'j1_joint' again (column 1)"),
        ("j1_joint,j3_joint,j4_joint\n0,0,0\n", ":1:4:", "got none for j2_joint"),
        ("t,j1_joint,j2_joint,j3_joint,j4_joint\n", None, "after the header, got none"),
        (
            "t,j1_joint,j2_joint,j3_joint,j4_joint\n1,0,0,0,0\n1,0,0,0,0\n",
            ":3:1:",
            "a time after 1 s",
        ),
        ("\n# nothing\n", None, "got no rows"),
    ],
)
def test_a_bad_csv_is_one_error_naming_file_line_and_column(
    tmp_path: Path, text: str, where: str | None, words: str
) -> None:
    """Each malformed joint path is refused with the file, line and column and what was
    expected there."""
    path = _csv(tmp_path, text)
    with pytest.raises(CsvError) as err:
        read_joint_path(path, JOINTS)
    message = str(err.value)
    assert message.startswith(str(path) + (where or ":"))
    assert words in message


def test_csv_reads_are_bounded_and_text_is_utf8(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A file larger than the limit is refused before it is parsed; bytes that are not
    UTF-8 are refused with their line."""
    monkeypatch.setattr(video, "MAX_CSV_BYTES", 64)
    with pytest.raises(FileTooLargeError, match="too large"):
        read_joint_path(_csv(tmp_path, "0,0,0,0\n" * 20), JOINTS)
    bad = tmp_path / "latin.csv"
    bad.write_bytes(b"0,0,0,0\n0,0,0,\xe9\n")
    with pytest.raises(CsvError, match=r"latin.csv:2: expected UTF-8 text, got byte 0xe9"):
        read_joint_path(bad, JOINTS)


def test_too_many_frames_are_refused_before_rendering(tmp_path: Path) -> None:
    """A time column spanning hours at the frame rate is refused, naming the limit."""
    jp = read_joint_path(_csv(tmp_path, "t,j1_joint,j2_joint,j3_joint,j4_joint\n0,0,0,0,0\n"
                              "36000,1,1,0.1,1\n"), JOINTS)  # fmt: skip
    with pytest.raises(VideoError, match=f"at most {video.MAX_FRAMES} frames"):
        jp.frames(25.0)


# ------------------------------------------------------------------ MP4 files
def test_render_q_path_writes_an_mp4_of_the_path(tmp_path: Path, scara4: Assembly) -> None:
    """``render --q-path`` writes an MP4 that decodes to the interpolated frame count, the
    size and the rate asked for; the first and last frames differ (the pose does); the
    first frame is the picture of the first row's pose with the same camera (within the
    compression's error)."""
    path = _csv(tmp_path, "t," + ",".join(JOINTS) + "\n0,0,0,0,0\n0.9,1.5,-1.5,0.05,1.5\n")
    out = tmp_path / "videos" / "scara.mp4"
    code = main([ "render", str(EXAMPLES / "scara_4dof.yaml"), "--q-path", str(path),
                  "--fps", "10", "--width", "128", "--height", "96", "-o", str(out)])  # fmt: skip
    assert code == 0
    frames, meta = _decode(out)
    assert len(frames) == 10  # t = 0, 0.1, ..., 0.9
    assert meta["size"] == (128, 96) and meta["fps"] == pytest.approx(10.0)
    assert all(f.shape == (96, 128, 3) for f in frames)
    first, last = frames[0].astype(int), frames[-1].astype(int)
    assert (np.abs(first - last).sum(axis=2) > 60).mean() > 0.01
    path_q = read_joint_path(path, JOINTS).frames(10.0)
    picture = tmp_path / "first.png"
    render_png(scara4, picture, path_q[0], width=128, height=96, frame=path_q)
    reference = iio.imread(picture).astype(int)
    same, moved = np.abs(first - reference), np.abs(last - reference)
    assert same.mean() < 3.5 and np.percentile(same, 99) < 40  # H.264's error only
    assert np.percentile(moved, 99) > 60  # the arm is elsewhere
    assert [p.name for p in out.parent.iterdir()] == ["scara.mp4"]  # no temporary left


def test_a_renderer_given_a_target_draws_its_marker(scara4: Assembly) -> None:
    """A renderer given a target draws its green marker there: beside another renderer
    without one (the same camera; each renders into its own framebuffer), only the
    marker's pixels differ, and they are green."""
    target = scara4.kinematics().position(scara4.home) + np.array([0.0, 0.08, 0.08])
    plain = RobotRenderer(scara4, 160, 120)
    marked = RobotRenderer(scara4, 160, 120, target=target)
    try:
        framing = plain.framing([scara4.home], [target])
        before = plain.image(framing=framing).astype(int)
        shown = marked.image(framing=framing).astype(int)
        after = plain.image(framing=framing).astype(int)
    finally:
        marked.close()
        plain.close()
    assert np.abs(before - after).max() <= 8  # the other renderer did not draw into it
    changed = np.abs(shown - before).sum(axis=2) > 30
    assert 5 <= changed.sum() <= 200
    green = shown[changed]
    assert (green[:, 1] > green[:, 0] + 30).mean() > 0.5


def test_output_is_atomic_and_never_replaces_a_folder(tmp_path: Path, scara4: Assembly) -> None:
    """A folder at the output path is refused and kept; an encoding that fails midway
    leaves the previous file as it was and no temporary file."""
    folder = tmp_path / "taken.mp4"
    (folder / "inside").mkdir(parents=True)
    with pytest.raises(VideoError, match="is there and not a file"):
        render_video(scara4, folder, [scara4.home], width=32, height=32)
    assert (folder / "inside").is_dir()

    out = tmp_path / "kept.mp4"
    out.write_bytes(b"previous")

    def frames():
        yield np.zeros((32, 32, 3), np.uint8)
        raise RuntimeError("renderer lost")

    with pytest.raises(VideoError, match="encoder failed: renderer lost"):
        write_mp4(out, frames(), 25.0)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.mp4", "taken.mp4"]


def test_odd_sizes_and_bad_rates_are_refused(tmp_path: Path, scara4: Assembly) -> None:
    """H.264 in yuv420p needs even sizes; the frame rate must be positive and bounded."""
    with pytest.raises(VideoError, match="even width and height"):
        render_video(scara4, tmp_path / "v.mp4", [scara4.home], width=33, height=32)
    with pytest.raises(VideoError, match="frame rate"):
        render_video(scara4, tmp_path / "v.mp4", [scara4.home], fps=0.0)
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--q", "0", "0", "0", "0"], "--q and --q-path: choose one"),
        (["--fps", "0"], "--fps: expected a frame rate above 0"),
        (["--width", "95"], "even width and height"),
        (["-o", "robot.png"], "-o: expected an .mp4 file with --q-path"),
    ],
)
def test_cli_usage_errors_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], words: str
) -> None:
    """Wrong options give one ``error:`` line and exit status 2."""
    path = _csv(tmp_path, "0,0,0,0\n")
    spec = str(EXAMPLES / "scara_4dof.yaml")
    assert main(["render", spec, "--q-path", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and words in err


def test_fps_without_a_path_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    """``--fps`` is for videos: without ``--q-path`` it is one error line, no picture."""
    assert main(["render", str(EXAMPLES / "scara_4dof.yaml"), "--fps", "10"]) == 2
    assert capsys.readouterr().err == "error: --fps needs --q-path (a video)\n"


def test_a_missing_video_extra_names_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without imageio-ffmpeg, ``render --q-path`` says which extra to install."""
    real = importlib.util.find_spec

    def find_spec(name: str, *args, **kwargs):
        return None if name == "imageio_ffmpeg" else real(name, *args, **kwargs)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    with pytest.raises(MissingExtraError, match=r"pip install 'modrobot\[video\]'"):
        video.need_video("this")
    path = _csv(tmp_path, "0,0,0,0\n")
    code = main(["render", str(EXAMPLES / "scara_4dof.yaml"), "--q-path", str(path),
                 "-o", str(tmp_path / "v.mp4")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "imageio_ffmpeg is not installed" in err and "pip install 'modrobot[video]'" in err
    assert not (tmp_path / "v.mp4").exists()
