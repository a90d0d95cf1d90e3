"""The robot drawn in a viser scene: its modules' visuals and colours, posed by ``q``.

The composed URDF is read by yourdfpy (primitives and meshes, each visual's material
colour, as :class:`viser.extras.ViserUrdf` reads it), and drawn as viser's helper draws it:
one scene frame per link, nested as the links are, each visual a mesh in its link's frame.
Posing the robot moves only the frames of the links that moving joints carry: viser's
helper moves every frame, fixed joints included (the 7 DoF HEBI arm has 40 joints, 7 of
them moving), which made it the slowest part of a slider's update
(``benchmarks/bench_viewer.py``).
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import BuildError

if TYPE_CHECKING:
    import viser

    from ..assembly.assembly import Assembly

ROOT = "/robot"
"""Scene node under which the robot is drawn (hide it to hide the robot)."""


class RobotScene:
    """An assembly drawn in a viser server's scene.

    Args:
        server: The viser server to draw in.
        asm: The assembly.
        root: Scene node to draw the robot under.

    Raises:
        BuildError: The URDF's actuated joints are not the assembly's.
    """

    def __init__(self, server: viser.ViserServer, asm: Assembly, root: str = ROOT) -> None:
        import yourdfpy

        urdf = yourdfpy.URDF.load(
            io.StringIO(asm.to_urdf()), build_scene_graph=True, load_meshes=True
        )
        self.urdf = urdf
        """The URDF drawn, as yourdfpy read it (its scene holds every visual)."""
        names = list(asm.joint_names)
        drawn = [str(n) for n in urdf.actuated_joint_names]
        if sorted(drawn) != sorted(names):
            raise BuildError(
                f"{asm.name}: the drawn URDF's joints {drawn} are not the assembly's {names}"
            )
        # yourdfpy orders its configuration by its own joint order; q is in the assembly's
        self._order = np.array([names.index(n) for n in drawn], dtype=int)
        graph = urdf.scene.graph
        parents = graph.transforms.parents

        def node(frame: str) -> str:
            """The scene node of a link or visual: its path from the root link."""
            path = []
            while frame != graph.base_frame:
                path.append(frame)
                frame = parents[frame]
            return "/".join([root, *reversed(path)])

        self.root = server.scene.add_frame(root, show_axes=False)
        joints = sorted(urdf.joint_map.values(), key=lambda j: node(j.child).count("/"))
        frames = {}
        for joint in joints:
            wxyz, position = _placement(urdf.get_transform(joint.child, joint.parent))
            frames[joint.name] = server.scene.add_frame(
                node(joint.child), show_axes=False, wxyz=wxyz, position=position
            )
        for name, mesh in urdf.scene.geometry.items():
            local = mesh.copy()
            local.apply_transform(urdf.get_transform(name, parents[name]))
            server.scene.add_mesh_trimesh(node(name), local)
        self._moving = [(j, frames[j.name]) for j in joints if j.type != "fixed"]
        self._links = {j.child: (j.parent, frames[j.name]) for j in joints}
        self._base = str(graph.base_frame)
        self.q = np.array(asm.home, dtype=float)
        self.pose(self.q)

    @property
    def visible(self) -> bool:
        """Whether the robot is drawn."""
        return bool(self.root.visible)

    @visible.setter
    def visible(self, value: bool) -> None:
        self.root.visible = value

    def pose(self, q: Any) -> None:
        """Draw the robot at ``q`` (one value per joint, in the assembly's order)."""
        self.q = np.array(q, dtype=float).reshape(-1)
        urdf = self.urdf
        urdf.update_cfg(self.q[self._order])
        for joint, frame in self._moving:
            frame.wxyz, frame.position = _placement(urdf.get_transform(joint.child, joint.parent))

    def drawn_pose(self, link: str) -> np.ndarray:
        """The pose of ``link`` as drawn (4x4, in the base frame): its scene frames'
        poses composed from the root."""
        pose = np.eye(4)
        while link != self._base:
            parent, frame = self._links[link]
            pose = _matrix(frame.wxyz, frame.position) @ pose
            link = parent
        return pose


def _placement(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """viser's ``wxyz`` and ``position`` of a 4x4 pose."""
    import viser.transforms as tf

    return np.asarray(tf.SO3.from_matrix(pose[:3, :3]).wxyz), np.array(pose[:3, 3])


def _matrix(wxyz: Any, position: Any) -> np.ndarray:
    """The 4x4 pose of viser's ``wxyz`` and ``position``."""
    import viser.transforms as tf

    out = np.eye(4)
    out[:3, :3] = tf.SO3(np.asarray(wxyz, dtype=float)).as_matrix()
    out[:3, 3] = position
    return out
