"""Writing a build folder atomically: everything is generated and checked in memory, written
into a temporary sibling folder, then swapped in place of the old one."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from ..._files import read_bounded
from ..._marked import MAX_MARKER_BYTES, FolderKind
from ...errors import BuildError, InputFileError
from .report import report_markdown
from .scene import ROBOT_FILE, assembly_scene

if TYPE_CHECKING:
    from ..assembly import Assembly

FILES = ("robot.urdf", "robot.xml", "scene.xml", "report.json", "report.md")
"""The files every build writes."""

MARKER = ".modrobot-build.json"
"""The file that marks a folder as a modrobot build: format, version and the files written."""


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
    scene = assembly_scene(asm, np.array(report["home_ee_position"]), report["reach"])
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


MAX_MESH_BYTES = 256 * 10**6
"""Largest mesh file a build reads [bytes]."""


def relocate_assets(asm: Assembly, outputs: dict[str, str]) -> dict[str, bytes]:
    """Point the mesh files of ``robot.urdf`` and ``robot.xml`` into the build's
    :data:`ASSETS` folder (``assets/<module>_<file name>``, names unique), in place, and
    check that the relocated MJCF loads; returns the content of each asset by build path
    (each mesh read bounded: at most :data:`MAX_MESH_BYTES`).

    Raises:
        BuildError: A mesh file is missing, or the relocated MJCF does not load.
        InputFileError: A mesh file cannot be read or is too large.
    """
    from lxml import etree

    from ..urdf import mesh_files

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
    # both are modrobot's and MuJoCo's own output (not user input), and MJCF bodies nest as
    # deep as the robot: no 256-level limit (lxml's default)
    parser = etree.XMLParser(huge_tree=True)
    for key, tag, attr in (("robot.urdf", "mesh", "filename"), ("robot.xml", "mesh", "file")):
        root = etree.fromstring(outputs[key].encode(), parser)
        for el in root.iter(tag):
            if el.get(attr) in placed:
                el.set(attr, placed[el.get(attr)])
        head = '<?xml version="1.0"?>\n' if key == "robot.urdf" else ""
        outputs[key] = head + etree.tostring(root, encoding="unicode", pretty_print=True)
    files = {name: read_bounded(src, MAX_MESH_BYTES, "mesh file") for name, src in assets.items()}
    try:
        mujoco.MjModel.from_xml_string(outputs["robot.xml"], assets=files)
        mujoco.MjModel.from_xml_string(
            outputs["scene.xml"], assets={**files, ROBOT_FILE: outputs["robot.xml"].encode()}
        )
    except ValueError as e:
        raise BuildError(
            f"the MJCF with relocated meshes does not load: {' '.join(str(e).split())}"
        ) from None
    return files


def write_build(asm: Assembly, out_dir: Path, validate: bool = False) -> BuildResult:
    """Generate every output of ``asm`` and put them in ``out_dir`` atomically.

    Mesh files are copied into ``out_dir/assets`` (the folder is self-contained). Beside
    the files, :data:`MARKER` lists what the build wrote: only a folder that is empty or
    holds nothing but what its marker lists (or a build of before the marker: exactly
    :data:`FILES` and its assets) is replaced. Leftovers of an interrupted build of
    ``out_dir`` (a dead process's hidden ``.NAME.tmp-*`` / ``.NAME.old-*``) are removed, or
    put back in place when ``out_dir`` is missing. Builds of one folder hold a lock on
    ``.NAME.lock`` beside it while they write: they follow each other.

    Raises:
        BuildError: Generation failed (nothing is written), ``out_dir`` cannot be created,
            or it exists and is neither empty nor an earlier build.
    """
    outputs = render_outputs(asm, validate)
    assets = relocate_assets(asm, outputs)
    out_dir = Path(out_dir)
    written = sorted([*outputs, *assets])
    with BUILD.replacing(out_dir, BuildError, written) as tmp:
        for name, text in outputs.items():
            (tmp / name).write_text(text, encoding="utf-8")
        for name, data in assets.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_bytes(data)
    report = json.loads(outputs["report.json"])
    files = {name: out_dir / name for name in outputs}
    if assets:
        files[ASSETS] = out_dir / ASSETS
    return BuildResult(out_dir, files, report)


def _legacy_build(folder: Path, files: list[str], folders: list[str]) -> str | None:
    """Why an unmarked ``folder`` is not a build of before the marker: exactly
    :data:`FILES`, with a ``report.json`` that parses, and an ``assets`` folder of files
    its ``robot.xml`` uses."""
    unknown = [
        f
        for f in files
        if f not in FILES and not (f.startswith(f"{ASSETS}/") and f.count("/") == 1)
    ]
    unknown += [d for d in folders if d != ASSETS]
    if unknown:
        return f"it holds {sorted(unknown)[0]}, which no build wrote (and no {MARKER})"
    missing = [f for f in FILES if f not in files]
    if missing:
        return f"it holds neither {MARKER} nor {missing[0]}"
    try:
        report = json.loads(read_bounded(folder / "report.json", MAX_MARKER_BYTES, "report"))
    except (UnicodeDecodeError, json.JSONDecodeError, InputFileError):
        report = None
    if not isinstance(report, dict) or not {"name", "dof"} <= set(report):
        return f"its report.json is not a build report (and it holds no {MARKER})"
    assets = [f for f in files if f.startswith(f"{ASSETS}/")]
    if assets:
        try:
            robot = read_bounded(folder / "robot.xml", MAX_MESH_BYTES, "MJCF").decode("utf-8")
        except (UnicodeDecodeError, InputFileError):
            robot = ""
        unused = [f for f in assets if f'"{f}"' not in robot]
        if unused:
            return f"it holds {unused[0]}, which its robot.xml does not use (and no {MARKER})"
    return None


BUILD = FolderKind(
    MARKER, "modrobot-build", "build", legacy=_legacy_build, writes=(*FILES, "assets/*")
)
"""Build folders: :data:`MARKER` lists the files written (see :mod:`modrobot._marked`)."""


def not_a_build(folder: Path) -> str | None:
    """Why ``folder`` is not provably a modrobot build folder, or ``None`` when it is one
    (or is empty): a build may be replaced, anything else may hold a user's files.

    A build folder holds :data:`MARKER` and nothing but the files it lists (some may have
    been deleted), or (a build of before the marker) exactly :data:`FILES`, with a
    ``report.json`` that parses, and an ``assets`` folder of files its ``robot.xml`` uses.
    """
    return BUILD.why_not(folder)


def recover_build(out_dir: Path) -> tuple[list[Path], list[Path]]:
    """Clean up after interrupted builds of ``out_dir`` (:meth:`FolderKind.recover`).

    Returns:
        The folders restored (as ``out_dir``) and the leftovers removed.
    """
    return BUILD.recover(out_dir)


def recover_builds(parent: Path) -> tuple[list[Path], list[Path]]:
    """:func:`recover_build` for every folder of ``parent`` with leftovers beside it.

    Returns:
        The build folders restored and the leftovers removed.
    """
    return BUILD.recover_all(parent)
