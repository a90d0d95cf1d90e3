"""Writing a build folder atomically: everything is generated and checked in memory, written
into a temporary sibling folder, then swapped in place of the old one."""

from __future__ import annotations

import json
import os
import shutil
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from .._files import (
    Leftover,
    folder_lock,
    folder_mode,
    leftover_targets,
    leftovers,
    read_bounded,
    remove_folder,
    replace_folder,
    temp_folder,
    write_atomic,
)
from ..errors import BuildError, InputFileError
from .report import report_markdown
from .scene import ROBOT_FILE, scene_xml

if TYPE_CHECKING:
    from .assembly import Assembly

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
    with ExitStack() as stack:
        try:
            out_dir.absolute().parent.mkdir(parents=True, exist_ok=True)
            stack.enter_context(folder_lock(out_dir))
            recover_build(out_dir)
        except OSError as e:
            raise BuildError(f"cannot create build folder {out_dir}: {e.strerror or e}") from None
        if out_dir.exists() or out_dir.is_symlink():
            why = not_a_build(out_dir)
            if why is not None:
                raise BuildError(
                    f"{out_dir} is not empty and not a modrobot build folder: {why}; "
                    "choose another output folder (-o), or move those files away"
                )
        try:
            tmp = temp_folder(out_dir)
        except OSError as e:
            raise BuildError(f"cannot create build folder {out_dir}: {e.strerror or e}") from None
        try:
            if out_dir.is_dir() and not (out_dir / MARKER).is_file() and any(out_dir.iterdir()):
                _mark(out_dir, _tree(out_dir)[0])  # a build of before the marker
            # first, in one write: an interrupted build leaves a marked (or empty) folder
            with (tmp / MARKER).open("x", encoding="utf-8") as f:
                f.write(_marker_text(written))
            for name, text in outputs.items():
                (tmp / name).write_text(text, encoding="utf-8")
            for name, data in assets.items():
                (tmp / name).parent.mkdir(parents=True, exist_ok=True)
                (tmp / name).write_bytes(data)
            for folder in {tmp, *((tmp / n).parent for n in assets)}:
                os.chmod(folder, folder_mode())
            replace_folder(tmp, out_dir, last=MARKER)
        except OSError as e:
            shutil.rmtree(tmp, ignore_errors=True)
            raise BuildError(f"cannot write build folder {out_dir}: {e.strerror or e}") from None
    report = json.loads(outputs["report.json"])
    files = {name: out_dir / name for name in outputs}
    if assets:
        files[ASSETS] = out_dir / ASSETS
    return BuildResult(out_dir, files, report)


MARKER_FORMAT = "modrobot-build"
MARKER_VERSION = 1
MAX_MARKER_BYTES = 10**6
"""Largest marker file read [bytes]."""


def _marker_text(files: list[str]) -> str:
    marker = {"format": MARKER_FORMAT, "version": MARKER_VERSION, "files": sorted(files)}
    return json.dumps(marker, indent=2) + "\n"


def _mark(folder: Path, files: list[str]) -> None:
    write_atomic(folder / MARKER, _marker_text(files))


def _tree(folder: Path) -> tuple[list[str], list[str], list[str]]:
    """Regular files, folders and other entries (links, pipes, ...) below ``folder``, as
    relative POSIX paths; links are not followed."""
    files: list[str] = []
    folders: list[str] = []
    odd: list[str] = []
    for root, dirs, names in os.walk(folder):
        here = Path(root)
        for name in list(dirs):
            rel = (here / name).relative_to(folder).as_posix()
            if (here / name).is_symlink():
                odd.append(rel)
                dirs.remove(name)
            else:
                folders.append(rel)
        for name in names:
            rel = (here / name).relative_to(folder).as_posix()
            is_file = (here / name).is_file() and not (here / name).is_symlink()
            (files if is_file else odd).append(rel)
    return sorted(files), sorted(folders), sorted(odd)


def _listed(folder: Path) -> set[str]:
    """The files the marker of ``folder`` lists (ValueError saying why it is not one)."""
    try:
        data = json.loads(read_bounded(folder / MARKER, MAX_MARKER_BYTES, "build marker"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ValueError("it does not parse as JSON") from None
    except InputFileError as e:
        raise ValueError(e.problem) from None
    if not isinstance(data, dict) or data.get("format") != MARKER_FORMAT:
        raise ValueError(f"its format is not {MARKER_FORMAT!r}")
    if data.get("version") != MARKER_VERSION:
        raise ValueError(f"version {data.get('version')!r}, this modrobot reads {MARKER_VERSION}")
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        raise ValueError("'files' is not a list of file names")
    for f in files:
        parts = f.split("/")
        if f.startswith("/") or any(p in ("", ".", "..") for p in parts) or f == MARKER:
            raise ValueError(f"it lists {f!r}, which is not a file inside the folder")
    return set(files)


def not_a_build(folder: Path) -> str | None:
    """Why ``folder`` is not provably a modrobot build folder, or ``None`` when it is one
    (or is empty): a build may be replaced, anything else may hold a user's files.

    A build folder holds :data:`MARKER` and nothing but the files it lists (some may have
    been deleted), or (a build of before the marker) exactly :data:`FILES`, with a
    ``report.json`` that parses, and an ``assets`` folder of files its ``robot.xml`` uses.
    """
    if folder.is_symlink():
        return "it is a symbolic link"
    if not folder.is_dir():
        return "it is not a folder"
    files, folders, odd = _tree(folder)
    if odd:
        return f"it holds {odd[0]}, which is not a regular file"
    if not files and not folders:
        return None
    if MARKER in files:
        try:
            listed = _listed(folder)
        except ValueError as e:
            return f"its {MARKER} is not a modrobot build marker ({e})"
        unknown = [f for f in files if f != MARKER and f not in listed]
        if unknown:
            return f"it holds {unknown[0]}, which its {MARKER} does not list"
        parents = {p.as_posix() for f in listed for p in Path(f).parents} - {"."}
        extra = [d for d in folders if d not in parents]
        if extra:
            return f"it holds the folder {extra[0]}, which its {MARKER} does not list"
        return None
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


def recover_build(out_dir: Path) -> tuple[list[Path], list[Path]]:
    """Clean up after interrupted builds of ``out_dir``: a dead process's ``.NAME.old-*``
    is put back in place when ``out_dir`` is missing, other leftovers of dead processes
    are removed; a leftover whose owner may be alive, or that holds anything a build
    did not write, is left alone. Call it holding :func:`folder_lock` of ``out_dir``.

    Returns:
        The folders restored (as ``out_dir``) and the leftovers removed.
    """
    restored: list[Path] = []
    removed: list[Path] = []
    for left in leftovers(out_dir):
        if left.owner_alive():
            continue
        if not _just_made(left) and not_a_build(left.path) is not None:
            continue
        try:
            if left.kind == "old" and not (out_dir.exists() or out_dir.is_symlink()):
                os.replace(left.path, out_dir)
                restored.append(left.path)
            else:
                remove_folder(left.path, last=MARKER)
                removed.append(left.path)
        except OSError:  # not ours to remove after all (permissions): left alone
            continue
    return restored, removed


def _just_made(left: Leftover) -> bool:
    """A new build's folder killed between creating its marker and writing it."""
    try:
        names = [p.name for p in left.path.iterdir()] if not left.path.is_symlink() else []
        return left.kind == "tmp" and names == [MARKER] and (left.path / MARKER).stat().st_size == 0
    except OSError:
        return False


def recover_builds(parent: Path) -> tuple[list[Path], list[Path]]:
    """:func:`recover_build` for every folder of ``parent`` with leftovers beside it.

    Returns:
        The build folders restored and the leftovers removed.
    """
    restored: list[Path] = []
    removed: list[Path] = []
    for target in leftover_targets(parent):
        with folder_lock(target):
            back, gone = recover_build(target)
        restored += [target] if back else []
        removed += gone
    return restored, removed
