"""The simulated scene of an assembly, compiled once per process and copied per task."""

from __future__ import annotations

import copy

import mujoco

from ..._memo import Memo
from ...assembly.assembly import Assembly
from ...assembly.outputs.mjcf import SimOptions
from ...assembly.outputs.scene import ROBOT_FILE, assembly_scene
from ...kinematics.workspace import estimate_reach

_SCENES: Memo[mujoco.MjModel] = Memo(64)


def scene_model(
    asm: Assembly, options: SimOptions | None = None, *, sky: bool = True
) -> mujoco.MjModel:
    """A private copy of the compiled ``scene.xml`` of ``asm`` (robot, floor, target).

    It is compiled from the same ``robot.xml`` text a build writes, so a task simulates
    exactly what ``modrobot build`` produces. ``sky=False``: without the skybox's
    texture, for a scene that is never rendered (compiled in about a millisecond instead
    of some twenty; the same simulation, see :func:`~modrobot.assembly.outputs.scene.
    scene_xml`).
    """
    options = options or SimOptions()
    key = f"{asm.key}:{options}:{'sky' if sky else 'no sky'}"

    def make() -> mujoco.MjModel:
        robot = asm.to_mjcf(options)
        kin = asm.kinematics()
        reach = estimate_reach(kin, samples=256)
        text = assembly_scene(asm, kin.position(asm.home), reach, sky=sky)
        return mujoco.MjModel.from_xml_string(text, assets={ROBOT_FILE: robot.encode()})

    return copy.copy(_SCENES.get(key, make))
