"""Hostile cases for training runs, as data: existing folders, resumes with other settings,
edited task files, damaged checkpoints, huge robot counts. Each is a user error: one line
``error: ...``, exit status 2, and nothing of a run lost or created."""

from __future__ import annotations

import json
import pickle
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest
import torch

from modrobot.cli import main
from tests.conftest import EXAMPLES

CONFIG = str(EXAMPLES / "mlsh_scara.yaml")
TINY = [
    "--set",
    "env.max_steps=10",
    "--num-envs",
    "2",
    "--envs-per-task",
    "1",
    "--warmup",
    "1",
    "--joint-updates",
    "2",
    "--total-steps",
    "60",
    "--epochs",
    "1",
    "--minibatch-size",
    "10",
    "--master-epochs",
    "1",
    "--eval-every",
    "2",
    "--eval-episodes",
    "1",
    "--checkpoint-every",
    "1",
    "--hidden",
    "8",
    "--master-hidden",
    "8",
    "--quiet",
]
"""A run of 3 iterations (2 environments x 10 steps each): about a second."""


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tiny run (trained once for the module; tests work on copies)."""
    run = tmp_path_factory.mktemp("finished") / "run"
    assert main(["train", CONFIG, "--out", str(run), *TINY]) == 0
    return run


@pytest.fixture
def run(finished: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(finished, copy)
    return copy


def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def refused(args: list[str], capsys: pytest.CaptureFixture[str], *needles: str) -> str:
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


# ---------------------------------------------------------------- item 2: no run overwritten
def _notes(folder: Path) -> None:
    folder.mkdir(exist_ok=True)
    (folder / "notes.txt").write_text("mine\n")


def _notes_in_tb(folder: Path) -> None:
    (folder / "tb" / "notes.txt").write_text("mine\n")


def _report_json(folder: Path) -> None:
    folder.mkdir(exist_ok=True)
    (folder / "report.json").write_text("{}\n")
    (folder / "config.yaml").write_text("algorithm: mlsh\ntasks: x.yaml\n")


OUT_REFUSED: list[tuple[str, Callable[[Path], None] | None, list[str], list[str]]] = [
    # (case, what else the run folder holds, extra flags, words of the message)
    (
        "finished run, no flag",
        None,
        [],
        ["holds a finished modrobot run: 3 iterations", "--resume", "--overwrite"],
    ),
    ("run plus a file of the user's, --overwrite", _notes, ["--overwrite"], ["notes.txt"]),
    ("run plus a file in tb/, --overwrite", _notes_in_tb, ["--overwrite"], ["notes.txt"]),
    ("resume and overwrite at once", None, ["--overwrite", "--resume"], ["--overwrite"]),
]


@pytest.mark.parametrize(
    ("case", "setup", "flags", "words"), OUT_REFUSED, ids=[c[0] for c in OUT_REFUSED]
)
def test_train_never_overwrites_a_run(
    run: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    setup: Callable[[Path], None] | None,
    flags: list[str],
    words: list[str],
) -> None:
    """``train --out RUN`` on an existing run is refused unless ``--resume`` or
    ``--overwrite``; ``--overwrite`` only removes a folder that holds a run and nothing
    else. Nothing in the folder changes."""
    if setup is not None:
        setup(run)
    before = snapshot(run)
    if "--resume" in flags:
        flags = [*flags, str(run)]
    refused(["train", CONFIG, "--out", str(run), *TINY, *flags], capsys, *words)
    assert snapshot(run) == before


def _experiment(folder: Path) -> None:
    """A hand-made experiment folder: a training config and its task set, as a run's."""
    (folder / "tasks").mkdir(parents=True)
    (folder / "config.yaml").write_text(
        (EXAMPLES / "mlsh_scara.yaml").read_text().replace("tasks:", "tasks: tasks/my.yaml #")
    )
    (folder / "tasks" / "my.yaml").write_text((EXAMPLES / "tasks" / "scara_paper.yaml").read_text())


FOREIGN: list[tuple[str, Callable[[Path], None]]] = [
    ("a folder of the user's", _notes),
    ("a build-like folder with config.yaml", _report_json),
    ("an experiment folder: a config and tasks, no metrics.csv", _experiment),
]


@pytest.mark.parametrize(("case", "setup"), FOREIGN, ids=[c[0] for c in FOREIGN])
@pytest.mark.parametrize("flags", [[], ["--overwrite"]], ids=["plain", "overwrite"])
def test_train_never_deletes_a_folder_it_did_not_write(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    setup: Callable[[Path], None],
    flags: list[str],
) -> None:
    folder = tmp_path / "mine"
    setup(folder)
    before = snapshot(folder)
    refused(["train", CONFIG, "--out", str(folder), *TINY, *flags], capsys, "not a modrobot run")
    assert snapshot(folder) == before


def test_train_overwrite_replaces_a_run_and_an_empty_folder_is_used(
    run: Path, tmp_path: Path
) -> None:
    (run / "checkpoint.pt").write_bytes(b"old")  # so that a leftover would show
    assert main(["train", CONFIG, "--out", str(run), *TINY, "--overwrite"]) == 0
    assert (run / "checkpoint.pt").read_bytes() != b"old"
    assert len(list((run / "tb").iterdir())) == 1  # one TensorBoard log, not two mixed
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["train", CONFIG, "--out", str(empty), *TINY]) == 0


def test_overwrite_never_removes_the_config_it_trains_on(
    run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A config kept inside the run folder it names is not removed by ``--overwrite``."""
    mine = run / "config.yaml"  # the run's own copy, given as the config to train
    before = snapshot(run)
    refused(["train", str(mine), "--out", str(run), *TINY, "--overwrite"], capsys, "would remove")
    assert snapshot(run) == before


# ---------------------------------------------------------------- items 3 and 5: resume
def _other_config(run: Path, tmp: Path, **changes: object) -> str:
    """The run's own config, with ``changes``, as a config file outside the run."""
    import yaml

    data = yaml.safe_load((run / "config.yaml").read_text())
    data["tasks"] = str((run / data["tasks"]).resolve())
    data.update(changes)
    path = tmp / "other.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


RESUME_REFUSED: list[tuple[str, Callable[[Path, Path], list[str]], list[str]]] = [
    # (case, the command line after "train", words of the message)
    (
        "config file with other total_steps and lr",
        lambda run, tmp: [
            _other_config(run, tmp, total_steps=400, sub_lr=0.001),
            "--resume",
            str(run),
        ],
        ["total_steps: 60 -> 400", "sub_lr: 0.0003 -> 0.001", "config.yaml"],
    ),
    (
        "a flag that changes what is learnt",
        lambda run, tmp: ["--resume", str(run), "--sub-lr", "0.001"],
        ["sub_lr: 0.0003 -> 0.001", "--total-steps"],
    ),
    (
        "an env setting",
        lambda run, tmp: ["--resume", str(run), "--set", "env.max_steps=12"],
        ["env"],
    ),
    (
        "a folder that does not exist",
        lambda run, tmp: ["--resume", str(tmp / "nothing")],
        ["nothing", "no such run folder"],
    ),
    (
        "an empty folder",
        lambda run, tmp: ["--resume", str(tmp / "empty")],
        ["empty", "no checkpoint"],
    ),
    (
        "--out elsewhere",
        lambda run, tmp: ["--resume", str(run), "--out", str(tmp / "elsewhere")],
        ["--out"],
    ),
]


@pytest.mark.parametrize(
    ("case", "argv", "words"), RESUME_REFUSED, ids=[c[0] for c in RESUME_REFUSED]
)
def test_resume_keeps_the_runs_settings(
    run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    argv: Callable[[Path, Path], list[str]],
    words: list[str],
) -> None:
    """A resumed run continues with its own saved settings: a config file or flags that
    differ are refused with the differing keys; nothing is created or changed."""
    (tmp_path / "empty").mkdir()
    before = snapshot(run)
    listing = sorted(p.name for p in tmp_path.iterdir())
    refused(["train", *argv(run, tmp_path), "--quiet"], capsys, *words)
    assert snapshot(run) == before
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "other.yaml") == [
        n for n in listing if n != "other.yaml"
    ]
    assert not any((tmp_path / "empty").iterdir())


def test_resume_without_config_uses_the_runs_settings(run: Path) -> None:
    """``train --resume RUN`` needs no config; a finished run stays finished; the same
    config given again is accepted."""
    summary = json.loads((run / "summary.json").read_text())
    assert main(["train", "--resume", str(run), "--quiet"]) == 0
    again = json.loads((run / "summary.json").read_text())
    assert again["env_steps"] == summary["env_steps"] == 60
    assert main(["train", CONFIG, "--resume", str(run), *TINY]) == 0


def test_resume_extends_a_run_with_total_steps_and_records_it(run: Path) -> None:
    assert main(["train", "--resume", str(run), "--total-steps", "100", "--quiet"]) == 0
    summary = json.loads((run / "summary.json").read_text())
    assert summary["env_steps"] == 100
    assert summary["resumes"][-1]["changed"] == {"total_steps": [60, 100]}
    assert summary["resumes"][-1]["env_steps"] == 60
    assert "total_steps: 100" in (run / "config.yaml").read_text()
    assert main(["train", "--resume", str(run), "--quiet"]) == 0  # the new total is kept
    assert json.loads((run / "summary.json").read_text())["env_steps"] == 100


# ---------------------------------------------------------------- item 5: fingerprints
EDITS: list[tuple[str, str, Callable[[Path], None]]] = [
    # (case, the file named in the message, the edit)
    (
        "a robot swapped for one with other joints",
        "01_scara_4dof.yaml",
        lambda run: shutil.copyfile(
            EXAMPLES / "scara_3dof.yaml", run / "tasks" / "files" / "01_scara_4dof.yaml"
        ),
    ),
    (
        "a target moved in the task set",
        "scara_paper.yaml",
        lambda run: (run / "tasks" / "scara_paper.yaml").write_text(
            (run / "tasks" / "scara_paper.yaml").read_text().replace("0.3325683", "0.31", 1)
        ),
    ),
    (
        "a robot file removed",
        "00_scara_3dof.yaml",
        lambda run: (run / "tasks" / "files" / "00_scara_3dof.yaml").unlink(),
    ),
]


@pytest.mark.parametrize(("case", "name", "edit"), EDITS, ids=[c[0] for c in EDITS])
@pytest.mark.parametrize("command", ["evaluate", "resume"])
def test_edited_task_files_are_named(
    run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    name: str,
    edit: Callable[[Path], None],
    command: str,
) -> None:
    """Evaluating or resuming a run whose task files changed since training is refused,
    naming the file."""
    edit(run)
    if command == "evaluate":
        argv = ["evaluate", str(run), "--episodes", "1", "--no-plots", "--out", str(tmp_path / "e")]
    else:
        argv = ["train", "--resume", str(run), "--total-steps", "100", "--quiet"]
    refused(argv, capsys, name, "changed since training")


# ---------------------------------------------------------------- item 17: checkpoints
class _Foreign:
    pass


def _foreign_pickle(path: Path) -> None:
    torch.save({"format": 1, "policy": _Foreign()}, path)


def _truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _plain_pickle(path: Path) -> None:
    path.write_bytes(pickle.dumps({"x": _Foreign()}))


def _text(path: Path) -> None:
    path.write_text("not a checkpoint\n")


DAMAGED: list[tuple[str, Callable[[Path], None]]] = [
    ("foreign objects saved by torch", _foreign_pickle),
    ("truncated", _truncated),
    ("a plain pickle", _plain_pickle),
    ("text", _text),
]


@pytest.mark.parametrize(("case", "damage"), DAMAGED, ids=[c[0] for c in DAMAGED])
def test_damaged_checkpoint_is_named_and_never_advises_unsafe_loading(
    run: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    damage: Callable[[Path], None],
) -> None:
    for name in ("best.pt", "checkpoint.pt"):
        damage(run / name)
    err = refused(
        ["evaluate", str(run), "--no-plots", "--out", str(tmp_path / "e")],
        capsys,
        "corrupt or not a modrobot checkpoint",
        str(run / "best.pt"),
    )
    assert "weights_only" not in err and "trust" not in err.lower()


# ---------------------------------------------------------------- item 7: generate -n
@pytest.mark.parametrize("n", ["10001", "1000000000", str(10**30)])
def test_generate_bounds_the_number_of_robots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], n: str
) -> None:
    out = tmp_path / "gen"
    refused(
        ["generate", str(EXAMPLES / "families" / "scara.yaml"), "-n", n, "-o", str(out)],
        capsys,
        "at most 10,000",
    )
    assert not out.exists()
