"""Writing a ROS 2 description package: every file generated in memory, written into a
temporary sibling folder, its xacro expanded there as a check, then swapped in place of the
old package (through :mod:`modrobot._marked`, as a build folder is)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ...._files import read_bounded
from ...._marked import FolderKind
from ....errors import Ros2Error
from ..build import MAX_MESH_BYTES
from .collisions import MARGIN, SAMPLES, DisabledPair, check_search, disabled_pairs
from .control import controllers, moveit_controllers_yaml, ros2_control_xacro, ros2_controllers_yaml
from .description import MESHES, description
from .groups import Groups, UrdfTree, planning_groups
from .launch import EXEC_DEPENDS, RVIZ, demo_launch, rviz_config, view_launch
from .moveit import joint_limits_yaml, kinematics_yaml, srdf
from .package import Maintainer, check_license, check_package_name, cmakelists, package_xml

if TYPE_CHECKING:
    from ...assembly import Assembly

MARKER = ".modrobot-ros2.json"
"""The file that marks a folder as a package written by modrobot (the files it holds)."""

FOLDERS = ("config", "launch", MESHES, "urdf")
"""The package's folders, installed into ``share/<name>`` (``meshes`` when it has any)."""

PACKAGE = FolderKind(
    MARKER,
    "modrobot-ros2",
    "ROS 2 package",
    writes=("package.xml", "CMakeLists.txt", *(f"{d}/*" for d in FOLDERS)),
)
"""ROS 2 package folders (see :mod:`modrobot._marked`)."""


@dataclass(frozen=True)
class Ros2Package:
    """What :func:`export_ros2` wrote.

    Attributes:
        out_dir: The package folder.
        name: The package name.
        files: The files written, relative to ``out_dir``, sorted.
        groups: The planning groups of the SRDF.
        disabled: The link pairs the SRDF disables.
        samples: Random configurations searched for pairs never in collision.
        margin: The distance under which links counted as in collision in that search [m].
    """

    out_dir: Path
    name: str
    files: tuple[str, ...]
    groups: Groups
    disabled: tuple[DisabledPair, ...]
    samples: int
    margin: float


def package_files(
    asm: Assembly,
    name: str,
    *,
    samples: int = SAMPLES,
    seed: int = 0,
    margin: float = MARGIN,
    maintainer: Maintainer | None = None,
    license_id: str = "Apache-2.0",
) -> tuple[dict[str, str], dict[str, Path], Groups, tuple[DisabledPair, ...]]:
    """The text of every file of the package, the source of each mesh (by package path),
    the planning groups and the disabled collision pairs."""
    urdf = asm.to_urdf()
    tree = UrdfTree.parse(urdf)
    groups = planning_groups(asm, tree)
    kin = asm.kinematics()
    disabled = disabled_pairs(kin, urdf, asm.home, samples=samples, seed=seed, margin=margin)
    desc = description(asm, name, urdf)
    folders = [d for d in FOLDERS if d != MESHES or desc.meshes]
    text = asm.description or f"The {asm.name} robot ({asm.dof} joints), composed by modrobot."
    texts = {
        "package.xml": package_xml(
            name, text, maintainer or Maintainer(), license_id, EXEC_DEPENDS
        ),
        "CMakeLists.txt": cmakelists(name, folders),
        f"urdf/{name}.urdf.xacro": desc.xacro,
        f"urdf/{name}.ros2_control.xacro": ros2_control_xacro(asm, name),
        "config/ros2_controllers.yaml": ros2_controllers_yaml(groups),
        "config/moveit_controllers.yaml": moveit_controllers_yaml(groups),
        f"config/{name}.srdf": srdf(asm, groups, tree.root, disabled),
        "config/joint_limits.yaml": joint_limits_yaml(asm),
        "config/kinematics.yaml": kinematics_yaml(groups),
        RVIZ: rviz_config(tree.root),
        "launch/view.launch.py": view_launch(name, tree.root),
        "launch/demo.launch.py": demo_launch(name, [c.name for c in controllers(groups)]),
    }
    return texts, desc.meshes, groups, disabled


def export_ros2(
    asm: Assembly,
    out_dir: str | Path,
    name: str | None = None,
    *,
    samples: int = SAMPLES,
    seed: int = 0,
    margin: float = MARGIN,
    maintainer: Maintainer | None = None,
    license_id: str = "Apache-2.0",
) -> Ros2Package:
    """Write ``asm`` as a ROS 2 description package (with its MoveIt configuration) into
    ``out_dir`` (see ``docs/ros2.md``).

    Args:
        asm: The robot.
        out_dir: The package folder: missing, empty, or a package this function wrote
            (replaced whole, atomically); anything else is refused.
        name: The package name (default: the robot's name).
        samples: Random configurations searched for link pairs never in collision.
        seed: Seed of those configurations.
        margin: Distance under which two links count as in collision in that search [m]
            (0: the MoveIt Setup Assistant's rule; see
            :mod:`~modrobot.assembly.outputs.ros2.collisions`).
        maintainer: The maintainer in ``package.xml``.
        license_id: The licence in ``package.xml`` (SPDX).

    Raises:
        PackageNameError: The name is not a valid ROS package name.
        Ros2Error: ``out_dir`` is in the way or cannot be written, ``samples`` is not
            positive, ``seed`` negative, a mesh file is not a regular file, or the
            written xacro does not expand.
        InputFileError: A mesh file cannot be read or is too large.
    """
    where = "--name" if name is not None else f"{asm.source or 'the robot'}: name"
    pkg = check_package_name(asm.name if name is None else name, where)
    check_search(samples, margin, seed)  # before the work: a wrong option fails at once
    check_license(license_id)
    check_meshes(asm)
    texts, meshes, groups, disabled = package_files(
        asm,
        pkg,
        samples=samples,
        seed=seed,
        margin=margin,
        maintainer=maintainer,
        license_id=license_id,
    )
    data = {path: read_bounded(src, MAX_MESH_BYTES, "mesh file") for path, src in meshes.items()}
    files = sorted([*texts, *data])
    out = Path(out_dir)
    with PACKAGE.replacing(out, Ros2Error, files) as tmp:
        for path, text in texts.items():
            (tmp / path).parent.mkdir(parents=True, exist_ok=True)
            (tmp / path).write_text(text, encoding="utf-8")
        for path, blob in data.items():
            (tmp / path).parent.mkdir(parents=True, exist_ok=True)
            (tmp / path).write_bytes(blob)
        check_expands(tmp / f"urdf/{pkg}.urdf.xacro", asm, pkg)
    return Ros2Package(out, pkg, tuple(files), groups, disabled, samples, margin)


def check_meshes(asm: Assembly) -> None:
    """Check that every mesh file of ``asm`` is a regular file, before MuJoCo, Pinocchio or
    a copy opens it (MuJoCo would wait forever on a named pipe).

    Raises:
        Ros2Error: A mesh file is missing, a folder, or another kind of file.
    """
    from ...urdf import mesh_file_problem

    problem = mesh_file_problem(asm.to_urdf())
    if problem is not None:
        raise Ros2Error(problem)


def expand(path: Path, **arguments: str) -> str:
    """The URDF of a package's xacro file, expanded by xacro with ``arguments``.

    Raises:
        Ros2Error: xacro fails.
    """
    import xacro

    try:
        doc = xacro.process_file(str(path), mappings=arguments)
    except Exception as e:  # xacro raises many kinds
        raise Ros2Error(f"{path}: xacro cannot expand it: {e}") from None
    return str(doc.toprettyxml(indent="  "))


def check_expands(path: Path, asm: Assembly, package: str) -> None:
    """Expand the written xacro: it must give the assembly's joints, and mesh files of the
    package only (``package://<package>/...``, present in the folder being written).

    Raises:
        Ros2Error: It does not expand, its joints differ, or a mesh is not the package's.
    """
    from ...urdf import mesh_files

    urdf = expand(path)
    tree = UrdfTree.parse(urdf)
    moving = [j for j, t in tree.types.items() if t in ("revolute", "continuous", "prismatic")]
    if sorted(moving) != sorted(asm.joint_names):
        raise Ros2Error(f"{path}: expands to joints {moving}, expected {list(asm.joint_names)}")
    folder = path.parent.parent
    for uri in mesh_files(urdf):
        rel = uri.removeprefix(f"package://{package}/")
        if rel == uri or not (folder / rel).is_file():
            raise Ros2Error(f"{path}: mesh {uri!r} is not a file of the package")
