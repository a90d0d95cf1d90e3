"""Writing a build folder atomically: everything is generated and checked in memory, written
into a temporary sibling folder, then swapped in place of the old one."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from ..errors import BuildError
from .report import report_markdown
from .scene import ROBOT_FILE, scene_xml

if TYPE_CHECKING:
    from .assembly import Assembly

FILES = ("robot.urdf", "robot.xml", "scene.xml", "report.json", "report.md")
"""The files every build writes."""


@dataclass(frozen=True)
class BuildResult:
    """What a build wrote.

    Attributes:
        out_dir: The build folder.
        files: Path of each file written, by name.
        report: The content of ``report.json``.
    """

    out_dir: Path
    files: dict[str, Path]
    report: dict[str, Any]


def render_outputs(asm: Assembly, validate: bool = False) -> dict[str, str]:
    """The text of every build file, generated and cross-checked in memory."""
    report = asm.report()
    urdf = asm.to_urdf()
    robot_xml = asm.to_mjcf()
    home_ee = np.array(report["home_ee_position"])
    base_xy = asm.kinematics().first_axis()[0]
    center = ((base_xy[0] + home_ee[0]) / 2, (base_xy[1] + home_ee[1]) / 2, home_ee[2] / 2)
    scene = scene_xml(asm.name, center, report["reach"], home_ee)
    try:  # the written XML must load, alone and in its scene
        mujoco.MjModel.from_xml_string(robot_xml)
        mujoco.MjModel.from_xml_string(scene, assets={ROBOT_FILE: robot_xml.encode()})
    except ValueError as e:
        raise BuildError(f"the generated MJCF does not load: {' '.join(str(e).split())}") from None
    if validate:
        validate_urdf(urdf)
    return {
        "robot.urdf": urdf,
        "robot.xml": robot_xml,
        "scene.xml": scene,
        "report.json": json.dumps(report, indent=2) + "\n",
        "report.md": report_markdown(report),
    }


def validate_urdf(text: str) -> None:
    """Check a URDF document with yourdfpy.

    Raises:
        BuildError: yourdfpy cannot load it or finds it invalid.
    """
    import io
    import logging

    import yourdfpy

    logger = logging.getLogger("yourdfpy")
    records: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record.getMessage())

    handler = _Collect(level=logging.WARNING)
    logger.addHandler(handler)
    try:
        robot = yourdfpy.URDF.load(
            io.StringIO(text),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
        valid = robot.validate()
    except Exception as e:  # yourdfpy raises many kinds
        raise BuildError(f"yourdfpy cannot load the URDF: {e}") from None
    finally:
        logger.removeHandler(handler)
    if not valid or records:
        raise BuildError("yourdfpy finds the URDF invalid: " + "; ".join(records or ["invalid"]))


def write_build(asm: Assembly, out_dir: Path, validate: bool = False) -> BuildResult:
    """Generate every output of ``asm`` and put them in ``out_dir`` atomically.

    Raises:
        BuildError: Generation failed (nothing is written), or ``out_dir`` exists and is
            neither empty nor an earlier build.
    """
    outputs = render_outputs(asm, validate)
    out_dir = Path(out_dir)
    if out_dir.exists() and not _replaceable(out_dir):
        raise BuildError(
            f"{out_dir} exists and is not a modrobot build folder (no report.json); "
            "choose another output folder or empty it"
        )
    parent = out_dir.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=parent))
    except OSError as e:
        raise BuildError(f"cannot create {parent}: {e.strerror}") from None
    try:
        for name, text in outputs.items():
            (tmp / name).write_text(text, encoding="utf-8")
        os.chmod(tmp, 0o755)
        _swap(tmp, out_dir)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise BuildError(f"cannot write {out_dir}: {e.strerror or e}") from None
    report = json.loads(outputs["report.json"])
    return BuildResult(out_dir, {name: out_dir / name for name in outputs}, report)


def _replaceable(folder: Path) -> bool:
    if not folder.is_dir():
        return False
    entries = list(folder.iterdir())
    return not entries or (folder / "report.json").is_file()


def _swap(new: Path, target: Path) -> None:
    """Put folder ``new`` at ``target``; an existing ``target`` is removed only after."""
    if not target.exists():
        os.replace(new, target)
        return
    old = target.with_name(f".{target.name}.old-{os.getpid()}")
    if old.exists():
        shutil.rmtree(old)
    os.replace(target, old)
    try:
        os.replace(new, target)
    except OSError:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)
