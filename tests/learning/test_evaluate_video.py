"""``modrobot evaluate --video``: an MP4 per task of its first episodes, the robot and
its target, one frame every stride control steps; recording changes no number."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning.results.evaluate import evaluate
from modrobot.learning.results.report import VideoOptions, load_run_numpy, taskset_of
from tests.conftest import EXAMPLES

iio = pytest.importorskip("imageio.v2", reason="the video extra (imageio) is not installed")
pytest.importorskip("imageio_ffmpeg", reason="the video extra (imageio-ffmpeg) is not installed")

PRETRAINED = EXAMPLES / "pretrained"
TASKS = ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]


@pytest.fixture(autouse=True)
def _egl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Render headless through EGL (read when a context is created, not at import)."""
    monkeypatch.setenv("MUJOCO_GL", "egl")


def test_recorded_joints_change_no_number_and_give_the_end_effector_path() -> None:
    """Episodes that record their joint positions (stepped one by one) are the batched
    episodes to the bit; the recorded joints put the end effector where it was seen."""
    cfg, policy, _ = load_run_numpy(PRETRAINED)
    ts = taskset_of(cfg)
    plain = evaluate(policy, ts, episodes=2, seed=7)
    recorded = evaluate(policy, ts, episodes=2, seed=7, record=1)
    for name in ts.task_names:
        for e, (x, y) in enumerate(zip(plain.episodes[name], recorded.episodes[name], strict=True)):
            assert np.array_equal(x.ee, y.ee) and np.array_equal(x.subpolicies, y.subpolicies)
            assert x.final_distance == y.final_distance and x.q is None
            assert (y.q is None) == (e > 0)
        episode = recorded.episodes[name][0]
        task = ts.tasks[ts.index(name)]
        assert episode.q is not None and episode.q.shape == (task.config.max_steps, task.dof)
        kin = task.assembly.kinematics()
        for t in (0, 57, len(episode.q) - 1):
            assert np.allclose(kin.position(episode.q[t], task.ee_frame), episode.ee[t], atol=1e-9)
    with pytest.raises(LearningError, match="record: expected 0 to 2"):
        evaluate(policy, ts, episodes=2, seed=7, record=3)


def test_evaluate_video_writes_one_mp4_per_task(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--video DIR``: one MP4 per task, each decoding to steps // stride frames of the
    size asked for, at the control rate over the stride; the JSON results are those
    without videos; first and last frames differ (the arm moved)."""
    common = ["evaluate", str(PRETRAINED), "--no-plots", "--json", "--episodes", "2"]
    assert main([*common, "--out", str(tmp_path / "plain")]) == 0
    plain = json.loads(capsys.readouterr().out)
    videos = tmp_path / "videos"
    argv = ["--video", str(videos), "--video-stride", "25", "--video-size", "64x48"]
    assert main([*common, "--out", str(tmp_path / "ev"), *argv]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out) == plain
    assert sorted(p.name for p in videos.iterdir()) == sorted(f"{t}.mp4" for t in TASKS)
    assert all(f"wrote video {videos / t}.mp4" in out.err for t in TASKS)
    cfg, _, _ = load_run_numpy(PRETRAINED)
    task = taskset_of(cfg).tasks[0]
    steps, control = task.config.max_steps, task.model.opt.timestep * task.config.substeps
    for name in TASKS:
        reader = iio.get_reader(videos / f"{name}.mp4")
        frames, meta = list(reader.iter_data()), reader.get_meta_data()
        reader.close()
        assert len(frames) == steps // 25 == 8
        assert meta["size"] == (64, 48)
        assert meta["fps"] == pytest.approx(1 / (25 * control))
        assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 40


def test_video_file_names() -> None:
    """A folder gets ``<task>.mp4`` (``-ep<e>`` for several episodes); an ``.mp4`` name
    is used as it is for one video, else as the stem of each."""
    one = VideoOptions(Path("v"))
    assert [p for _, _, p in one.targets(["a", "b/c"])] == [Path("v/a.mp4"), Path("v/b_c.mp4")]
    two = VideoOptions(Path("v"), episodes=2)
    assert [(t, e, p.name) for t, e, p in two.targets(["a"])] == [
        ("a", 0, "a-ep0.mp4"),
        ("a", 1, "a-ep1.mp4"),
    ]
    file = VideoOptions(Path("out/run.mp4"))
    assert [p for _, _, p in file.targets(["a"])] == [Path("out/run.mp4")]
    assert [p for _, _, p in file.targets(["a", "b"])] == [
        Path("out/run-a.mp4"),
        Path("out/run-b.mp4"),
    ]


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--video-stride", "3"], "--video-stride needs --video"),
        (["--video", "V", "--video-episodes", "3"], "--video-episodes: expected 1 to 2"),
        (["--video", "V", "--video-stride", "0"], "--video-stride: expected a positive"),
        (["--video", "V", "--video-stride", "500"], "expected at most the episode's 200 steps"),
        (["--video", "V", "--video-size", "65x48"], "--video-size: expected an even width"),
        (["--video", "V", "--video-size", "big"], "--video-size: expected WIDTHxHEIGHT"),
        (["--video", str(PRETRAINED / "v")], "evaluate never writes into a run"),
        (["--out", "ev", "--video", "ev/videos"], "the results folder ev or inside it"),
    ],
)
def test_video_options_are_checked(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    argv: list[str],
    words: str,
) -> None:
    """Wrong video options give one ``error:`` line and exit status 2, nothing written
    in the run folder."""
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in PRETRAINED.iterdir())
    code = main(["evaluate", str(PRETRAINED), "--no-plots", "--episodes", "2", *argv])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert words in err
    assert sorted(p.name for p in PRETRAINED.iterdir()) == before


def test_a_missing_video_extra_is_named_before_the_evaluation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Without imageio, ``evaluate --video`` stops at once with the pip extra to install,
    writing nothing."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a, **k: None if name == "imageio" else real(name, *a, **k),
    )
    monkeypatch.chdir(tmp_path)
    code = main(["evaluate", str(PRETRAINED), "--no-plots", "--video", "v"])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "error: modrobot evaluate --video needs the 'video' extra (imageio is not "
        "installed): pip install 'modrobot[video]'\n"
    )
    assert list(tmp_path.iterdir()) == []
