"""The robot drawn in a viser scene: its modules' visuals and colours, posed by ``q``.

The composed URDF is read by yourdfpy (primitives and meshes, each visual's material
colour) and drawn by viser's own :class:`viser.extras.ViserUrdf`: one scene frame per URDF
joint, each visual a mesh under its link's frame. Posing the robot moves those frames.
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
        server: The viser server (or one client) to draw in.
        asm: The assembly.
        root: Scene node to draw the robot under.

    Raises:
        BuildError: The URDF's actuated joints are not the assembly's.
    """

    def __init__(self, server: viser.ViserServer, asm: Assembly, root: str = ROOT) -> None:
        import yourdfpy
        from viser.extras import ViserUrdf

        urdf = yourdfpy.URDF.load(
            io.StringIO(asm.to_urdf()), build_scene_graph=True, load_meshes=True
        )
        names = list(asm.joint_names)
        drawn = [str(n) for n in urdf.actuated_joint_names]
        if sorted(drawn) != sorted(names):
            raise BuildError(
                f"{asm.name}: the drawn URDF's joints {drawn} are not the assembly's {names}"
            )
        # yourdfpy orders its configuration by its own joint order; q is in the assembly's
        self._order = np.array([names.index(n) for n in drawn], dtype=int)
        self.root = server.scene.add_frame(root, show_axes=False)
        self.urdf = urdf
        """The URDF drawn, as yourdfpy read it (its scene holds every visual)."""
        self._urdf = ViserUrdf(server, urdf, root_node_name=root)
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
        self._urdf.update_cfg(self.q[self._order])
