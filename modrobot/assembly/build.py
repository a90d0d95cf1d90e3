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

from .._files import replace_folder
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


ASSETS = "assets"
"""Folder of a build that holds the mesh files its URDF and MJCF refer to."""


def relocate_assets(asm: Assembly, outputs: dict[str, str]) -> dict[str, Path]:
    """Point the mesh files of ``robot.urdf`` and ``robot.xml`` into the build's
    :data:`ASSETS` folder (``assets/<module>_<file name>``, names unique), in place, and
    check that the relocated MJCF loads; returns the source of each asset by build path.

    Raises:
        BuildError: A mesh file is missing, or the relocated MJCF does not load.
    """
    from lxml import etree

    from .urdf import mesh_files

    sources = [Path(f) for f in mesh_files(outputs["robot.urdf"])]
    if not sources:
        return {}
    folders = {inst.module.name: inst.module.path.resolve() for inst in asm.instances}
    placed: dict[str, str] = {}
    assets: dict[str, Path] = {}
    for src in sources:
        if not src.is_file():
            raise BuildError(f"mesh file {src} does not exist")
        owner = next((m for m, d in folders.items() if src.is_relative_to(d)), None)
        flat = src.name if owner is None else f"{owner}_{src.stem}{src.suffix}"
        name, n = f"{ASSETS}/{flat}", 1
        while name in assets:  # file names must be unique (MuJoCo's asset names)
            n += 1
            name = f"{ASSETS}/{Path(flat).stem}_{n}{src.suffix}"
        placed[str(src)] = name
        assets[name] = src
    for key, tag, attr in (("robot.urdf", "mesh", "filename"), ("robot.xml", "mesh", "file")):
        root = etree.fromstring(outputs[key].encode())
        for el in root.iter(tag):
            if el.get(attr) in placed:
                el.set(attr, placed[el.get(attr)])
        head = '<?xml version="1.0"?>\n' if key == "robot.urdf" else ""
        outputs[key] = head + etree.tostring(root, encoding="unicode", pretty_print=True)
    files = {name: src.read_bytes() for name, src in assets.items()}
    try:
        mujoco.MjModel.from_xml_string(outputs["robot.xml"], assets=files)
        mujoco.MjModel.from_xml_string(
            outputs["scene.xml"], assets={**files, ROBOT_FILE: outputs["robot.xml"].encode()}
        )
    except ValueError as e:
        raise BuildError(
            f"the MJCF with relocated meshes does not load: {' '.join(str(e).split())}"
        ) from None
    return assets


def write_build(asm: Assembly, out_dir: Path, validate: bool = False) -> BuildResult:
    """Generate every output of ``asm`` and put them in ``out_dir`` atomically.

    Mesh files are copied into ``out_dir/assets`` (the folder is self-contained).

    Raises:
        BuildError: Generation failed (nothing is written), or ``out_dir`` exists and is
            neither empty nor an earlier build.
    """
    outputs = render_outputs(asm, validate)
    assets = relocate_assets(asm, outputs)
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
        for name, src in assets.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, tmp / name)
        os.chmod(tmp, 0o755)
        replace_folder(tmp, out_dir)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise BuildError(f"cannot write {out_dir}: {e.strerror or e}") from None
    report = json.loads(outputs["report.json"])
    files = {name: out_dir / name for name in outputs}
    if assets:
        files[ASSETS] = out_dir / ASSETS
    return BuildResult(out_dir, files, report)


def _replaceable(folder: Path) -> bool:
    if not folder.is_dir():
        return False
    entries = list(folder.iterdir())
    return not entries or (folder / "report.json").is_file()
