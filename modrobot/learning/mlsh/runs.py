"""Run folders: what a run folder may hold, starting a run in a folder without losing
anything, the settings a resumed run continues with, and the record of its task files.

A folder is *provably a modrobot run* when it holds ``config.yaml`` (a mapping with
``algorithm`` and ``tasks``) and nothing but the files ``modrobot train``, ``evaluate``
(older versions wrote into the run) and ``export`` write. Only such a folder is ever
removed (``train --overwrite``), file by file; a folder holding anything else is refused.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..._files import read_bounded
from ..._yaml import MAX_BYTES, load_yaml, read_source
from ...errors import LearningError, ModrobotError

RUN_FILES = frozenset(
    {
        "config.yaml",
        "metrics.csv",
        "checkpoint.pt",
        "best.pt",
        "summary.json",
        "policy.ts",
        "results.json",
        "results.md",
        "learning_curve.png",
        "trajectories.png",
        "subpolicies.png",
    }
)
"""Files a run folder may hold at its top level (besides ``tb/`` and ``tasks/``)."""

_TEMP = re.compile(r"^\.(?P<name>[^/]+)\.[^/.]+\.tmp$")  # write_atomic's temporary files
_EVENTS = re.compile(r"^events\.out\.tfevents\.[\w.\-]+$")
_TASK_FILE = re.compile(r"^\d\d_[^/]+$")


def _own_file(name: str, allowed: frozenset[str] | None, pattern: re.Pattern[str] | None) -> bool:
    temp = _TEMP.match(name)
    if temp:
        name = temp.group("name")
    if allowed is not None and name in allowed:
        return True
    return pattern is not None and bool(pattern.match(name))


def foreign_entries(run: Path) -> list[str]:
    """What in ``run`` modrobot did not write (relative paths; empty for a pure run)."""
    out: list[str] = []

    def files_only(
        folder: Path, allowed: frozenset[str] | None, pattern: re.Pattern[str] | None
    ) -> None:
        for p in sorted(folder.iterdir()):
            if p.is_symlink() or not p.is_file() or not _own_file(p.name, allowed, pattern):
                out.append(str(p.relative_to(run)))

    for p in sorted(run.iterdir()):
        rel = p.name
        if p.is_symlink():
            out.append(rel)
        elif p.is_dir() and rel == "tb":
            files_only(p, None, _EVENTS)
        elif p.is_dir() and rel == "tasks":
            for q in sorted(p.iterdir()):
                if q.is_dir() and not q.is_symlink() and q.name == "files":
                    files_only(q, None, _TASK_FILE)
                elif (
                    q.is_symlink()
                    or not q.is_file()
                    or not _own_file(q.name, None, re.compile(r"^[^/]+\.ya?ml$"))
                ):
                    out.append(str(q.relative_to(run)))
        elif not p.is_file() or not _own_file(rel, RUN_FILES, None):
            out.append(rel)
    return out


def _run_config(run: Path) -> dict[str, Any] | None:
    path = run / "config.yaml"
    if not path.is_file():
        return None
    try:
        data = load_yaml(read_source(path), str(path))
    except Exception:  # not ours: any YAML problem means "not provably a run"
        return None
    if isinstance(data, dict) and "algorithm" in data and "tasks" in data:
        return data
    return None


def describe_run(run: Path) -> str:
    """A few words on the state of a run folder, for messages."""
    try:
        summary = json.loads(read_bounded(run / "summary.json", MAX_BYTES, "summary"))
        return (
            f"a finished modrobot run: {summary['iterations']} iterations, "
            f"{summary['env_steps']:,} env steps"
        )
    except (ModrobotError, ValueError, KeyError, TypeError):
        return "an unfinished modrobot run"


PROOF = "metrics.csv"
"""The file every run writes as it starts, beside ``config.yaml``: a folder without it is
not provably a run (a hand-made experiment folder holds a config and tasks too)."""


def prepare_new_run(
    run: Path,
    *,
    overwrite: bool = False,
    remove: bool = True,
    inputs: Sequence[str | Path] = (),
) -> None:
    """Make sure a new run can start in ``run``: it does not exist, is empty, or (with
    ``overwrite``) is provably a modrobot run, which is removed (when ``remove``).

    Args:
        inputs: Files the new run reads (its config, its task set): an ``overwrite`` that
            would remove one of them is refused.

    Raises:
        LearningError: ``run`` holds a run (and no ``overwrite``), or anything else.
    """
    run = Path(run)
    if not run.exists() and not run.is_symlink():
        return
    if not run.is_dir():
        raise LearningError(f"{run}: exists and is not a folder; choose another --out")
    if not any(run.iterdir()):
        return
    foreign = foreign_entries(run)
    if _run_config(run) is None or not (run / PROOF).is_file() or foreign:
        listed = ", ".join(foreign[:4]) + (", ..." if len(foreign) > 4 else "")
        held = f"; it holds {listed}" if foreign else ""
        raise LearningError(
            f"{run}: not empty and not a modrobot run{held}; choose another --out "
            "(modrobot removes only a folder it can prove it wrote)"
        )
    if not overwrite:
        raise LearningError(
            f"{run}: holds {describe_run(run)}; continue it with --resume {run}, or "
            "replace it with --overwrite (removes the old run first)"
        )
    inside = [str(p) for p in inputs if Path(p).resolve().is_relative_to(run.resolve())]
    if inside:
        raise LearningError(
            f"{run}: --overwrite would remove {inside[0]}, which this run reads; keep the "
            "config and task files outside the run folder, or choose another --out"
        )
    if remove:
        remove_run(run)


def remove_run(run: Path) -> None:
    """Remove a run's own files (file by file, then its own subfolders); ``run`` stays,
    empty. Anything that appeared meanwhile is left, and the removal stops with an error."""
    if foreign_entries(run):
        raise LearningError(f"{run}: changed while it was being replaced; nothing more removed")
    for sub in ("tb", "tasks/files", "tasks"):
        folder = run / sub
        if folder.is_dir():
            for p in folder.iterdir():
                if p.is_file():
                    p.unlink()
    for p in run.iterdir():
        if p.is_file():
            p.unlink()
    for sub in ("tasks/files", "tasks", "tb"):
        folder = run / sub
        if folder.is_dir():
            try:
                folder.rmdir()
            except OSError:
                raise LearningError(
                    f"{folder}: changed while the run was being replaced; left as it is"
                ) from None


# ---------------------------------------------------------------------- task files
def task_files(run: Path) -> dict[str, str]:
    """SHA-256 of each file of the run's copy of its task set (``tasks/``), by path."""
    folder = Path(run) / "tasks"
    if not folder.is_dir():
        return {}
    return {
        str(p.relative_to(run)): hashlib.sha256(read_bounded(p, MAX_BYTES, "task file")).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not _TEMP.match(p.name)
    }


def changed_task_files(run: Path, recorded: Mapping[str, str]) -> list[str]:
    """The task files of ``run`` that differ from ``recorded`` (changed, missing, added)."""
    now = task_files(run)
    return sorted(k for k in set(now) | set(recorded) if now.get(k) != recorded.get(k))


def check_task_files(run: Path, state: Mapping[str, Any], checkpoint: Path) -> None:
    """Refuse a run whose task files changed since training (when the checkpoint recorded
    them), naming the files.

    Raises:
        LearningError: A file of ``run/tasks`` changed, is missing or was added.
    """
    recorded = state.get("task_files")
    if not recorded:
        return
    changed = changed_task_files(run, recorded)
    if changed:
        listed = ", ".join(str(Path(run) / c) for c in changed[:3])
        more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
        raise LearningError(
            f"{listed}{more}: changed since training (the run's copy of its task set, "
            f"recorded in {checkpoint}); restore the file or train a new run"
        )


# ---------------------------------------------------------------------- resumed settings
def _fmt(value: Any) -> str:
    return repr(value) if not isinstance(value, Mapping) else json.dumps(dict(value))


def resume_settings(
    run: Path,
    *,
    config: str | None,
    flags: Mapping[str, Any],
    sets: Sequence[str],
    resumable: Sequence[str],
) -> tuple[Any, dict[str, tuple[Any, Any]]]:
    """The settings a resumed run continues with: the run's own ``config.yaml``, with the
    allowed changes (``resumable``) given as flags applied.

    Args:
        run: The run folder.
        config: A config file given as well (it must describe the same run).
        flags: Settings given as ``--flag`` on the command line.
        sets: ``--set KEY=VALUE`` items.
        resumable: Settings that flags may change.

    Returns:
        The config and the applied changes ``{key: (old, new)}``.

    Raises:
        LearningError: No run there, or the config file or a flag differs from the run's
            settings (besides the allowed changes given as flags), with the keys.
    """
    from .train_config import SAVED_DEFAULTS, TrainConfig

    run = Path(run)
    if not run.is_dir():
        raise LearningError(f"{run}: no such run folder (start a run with modrobot train CONFIG)")
    if not (run / "checkpoint.pt").is_file():
        raise LearningError(
            f"{run}: no checkpoint there, nothing to resume (start a run with "
            f"modrobot train CONFIG --out {run})"
        )
    if not (run / "config.yaml").is_file():
        raise LearningError(f"{run}: no config.yaml; not a modrobot run folder")
    saved = TrainConfig.from_yaml(run / "config.yaml", saved=True)
    base = saved.to_dict()
    older = {k: base[k] for k in SAVED_DEFAULTS}  # what a config file without them meant
    start = TrainConfig.from_yaml(config, defaults=older).to_dict() if config else base
    wanted = TrainConfig.from_dict({**start, **flags}, where="flags").with_overrides(sets)
    now = wanted.to_dict()
    changes = {k: (base[k], now[k]) for k in base if k != "tasks" and base[k] != now[k]}
    if config is not None and _task_fingerprint(now["tasks"], saved.env) != _task_fingerprint(
        saved.tasks, saved.env
    ):
        changes["tasks"] = (base["tasks"], now["tasks"])
    explicit = set(flags) | {item.partition("=")[0] for item in sets}
    refused = {k: c for k, c in changes.items() if k not in resumable or k not in explicit}
    if refused:
        detail = "; ".join(f"{k}: {_fmt(a)} -> {_fmt(b)}" for k, (a, b) in refused.items())
        given = f"{config} and the flags differ" if config is not None else "the flags differ"
        raise LearningError(
            f"{run}: a resumed run continues with its own settings ({run / 'config.yaml'}); "
            f"{given} from them: {detail}. Resume with modrobot train --resume {run} "
            "(no config needed); only these may change, as flags: "
            + ", ".join("--" + k.replace("_", "-") for k in resumable)
            + " (to extend a run: --total-steps N)"
        )
    return wanted, changes


def _task_fingerprint(tasks: str, env: Mapping[str, Any]) -> str:
    from ..envs.taskset import TaskSet

    return TaskSet.from_yaml(tasks, env=dict(env), schedule="fixed").fingerprint()
