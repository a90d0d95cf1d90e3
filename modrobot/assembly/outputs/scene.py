"""``scene.xml``: the robot in a world with a floor, light, camera and a target marker."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...modules.parameters import format_float

if TYPE_CHECKING:
    from ..assembly import Assembly

ROBOT_FILE = "robot.xml"
TARGET = "target"
"""Name of the target's mocap body, geom and site in the scene."""


def _fmt(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(format_float(float(v)) for v in values)


def assembly_scene(
    asm: Assembly, home_ee: Sequence[float] | np.ndarray, reach: float, *, sky: bool = True
) -> str:
    """The scene document of ``asm``: the camera looks halfway between the first joint's
    axis and the end effector at home (``home_ee``), at half its height, and frames
    ``reach``; the target starts at the end effector. ``modrobot build`` and the learning
    tasks both make their scene here (``sky``: as :func:`scene_xml`)."""
    axis_point = asm.kinematics().first_axis()[0]
    center = (
        (axis_point[0] + home_ee[0]) / 2,
        (axis_point[1] + home_ee[1]) / 2,
        home_ee[2] / 2,
    )
    return scene_xml(asm.name, center, reach, home_ee, sky=sky)


def scene_xml(
    name: str,
    center: Sequence[float],
    extent: float,
    target: Sequence[float] | np.ndarray,
    robot_file: str = ROBOT_FILE,
    *,
    sky: bool = True,
) -> str:
    """The scene document, including ``robot_file``.

    Args:
        name: Robot name (the scene model is ``<name>_scene``).
        center: Point the camera looks at [m].
        extent: Size of the robot's working volume [m], to frame the camera.
        target: Initial position of the target marker [m].
        robot_file: The robot MJCF to include.
        sky: With the skybox's gradient texture. MuJoCo generates it when it compiles
            the scene (most of the compile: about 20 ms); it is only ever seen, so a
            scene that is simulated and never rendered leaves it out (the same
            simulation: the floor, its texture and everything else are there).
    """
    extent = max(float(extent), 0.05)
    root = ET.Element("mujoco", {"model": f"{name}_scene"})
    ET.SubElement(root, "include", {"file": robot_file})
    ET.SubElement(root, "statistic", {"center": _fmt(center), "extent": format_float(extent)})
    visual = ET.SubElement(root, "visual")
    ET.SubElement(
        visual,
        "headlight",
        {"diffuse": "0.6 0.6 0.6", "ambient": "0.35 0.35 0.35", "specular": "0 0 0"},
    )
    ET.SubElement(visual, "rgba", {"haze": "0.15 0.25 0.35 1"})
    ET.SubElement(
        visual,
        "global",
        {"azimuth": "135", "elevation": "-25", "offwidth": "1280", "offheight": "960"},
    )
    asset = ET.SubElement(root, "asset")
    if sky:
        ET.SubElement(
            asset,
            "texture",
            {
                "type": "skybox",
                "builtin": "gradient",
                "rgb1": "0.3 0.5 0.7",
                "rgb2": "0 0 0",
                "width": "512",
                "height": "3072",
            },
        )
    ET.SubElement(
        asset,
        "texture",
        {
            "type": "2d",
            "name": "groundplane",
            "builtin": "checker",
            "mark": "edge",
            "rgb1": "0.2 0.3 0.4",
            "rgb2": "0.1 0.2 0.3",
            "markrgb": "0.8 0.8 0.8",
            "width": "300",
            "height": "300",
        },
    )
    ET.SubElement(
        asset,
        "material",
        {
            "name": "groundplane",
            "texture": "groundplane",
            "texuniform": "true",
            "texrepeat": "5 5",
            "reflectance": "0.2",
        },
    )
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world,
        "light",
        {
            "name": "sun",
            "pos": _fmt((0, 0, 4 * extent + 1)),
            "dir": "0 0 -1",
            "directional": "true",
        },
    )
    ET.SubElement(
        world,
        "geom",
        {
            "name": "floor",
            "type": "plane",
            "size": "0 0 0.05",
            "material": "groundplane",
            "contype": "1",
            "conaffinity": "1",
            "group": "0",
        },
    )
    ET.SubElement(world, "camera", camera_attributes(center, extent))
    body = ET.SubElement(world, "body", {"name": TARGET, "mocap": "true", "pos": _fmt(target)})
    ET.SubElement(
        body,
        "geom",
        {
            "name": TARGET,
            "type": "sphere",
            "size": "0.012",
            "rgba": "0.1 0.85 0.25 0.55",
            "contype": "0",
            "conaffinity": "0",
            "group": "1",
        },
    )
    ET.SubElement(body, "site", {"name": TARGET, "size": "0.004", "rgba": "0.1 0.85 0.25 1"})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def camera_attributes(center: Sequence[float], extent: float) -> dict[str, str]:
    """A fixed camera ``overview`` looking at ``center`` from above and aside."""
    azimuth, elevation = math.radians(135.0), math.radians(30.0)
    distance = 2.2 * extent + 0.3
    direction = (
        math.cos(elevation) * math.cos(azimuth),
        math.cos(elevation) * math.sin(azimuth),
        math.sin(elevation),
    )
    pos = [c + distance * d for c, d in zip(center, direction, strict=True)]
    # x axis horizontal, to the right of the view; y = direction x x points up in the image
    x_axis = (-math.sin(azimuth), math.cos(azimuth), 0.0)
    fwd = tuple(-d for d in direction)
    y_axis = (
        x_axis[1] * fwd[2] - x_axis[2] * fwd[1],
        x_axis[2] * fwd[0] - x_axis[0] * fwd[2],
        x_axis[0] * fwd[1] - x_axis[1] * fwd[0],
    )
    return {
        "name": "overview",
        "mode": "fixed",
        "pos": _fmt(pos),
        "xyaxes": _fmt((*x_axis, *y_axis)),
    }
