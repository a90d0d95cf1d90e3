"""The package files of a ROS 2 description package, as ``ros2 pkg create --build-type
ament_cmake`` leaves them: ``package.xml`` (format 3, REP 149) and ``CMakeLists.txt``
installing the package's folders into ``share/<name>``; and the package name's check.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from lxml import etree as ET

from ....errors import PackageNameError, Ros2Error

PACKAGE_NAME = re.compile(r"[a-z][a-z0-9_]*")
"""ROS's rule for package names (REP 144), with no ``__`` (reserved by the tools)."""

EMAIL = re.compile(
    r"[-a-zA-Z0-9_%+]+(\.[-a-zA-Z0-9_%+]+)*@[-a-zA-Z0-9%]+(\.[-a-zA-Z0-9%]+)*\.[a-zA-Z]{2,}"
)
"""The e-mail addresses package.xml accepts (its schema's ``EmailType``)."""

VERSION = "0.1.0"
"""Version of a new package."""


@dataclass(frozen=True)
class Maintainer:
    """The maintainer named in ``package.xml``.

    Attributes:
        name: Their name.
        email: Their e-mail address.
    """

    name: str = "modrobot user"
    email: str = "user@example.com"

    @classmethod
    def parse(cls, text: str) -> Maintainer:
        """``"Name <email>"`` (as git writes an author).

        Raises:
            Ros2Error: Not of that form, or an address package.xml does not accept.
        """
        match = re.fullmatch(r"\s*([^<>]+?)\s*<([^<>\s]+)>\s*", text)
        if match is None:
            raise Ros2Error(f"--maintainer: expected 'Name <email>', got {text!r}")
        name, email = match.groups()
        if EMAIL.fullmatch(email) is None:
            raise Ros2Error(
                f"--maintainer: expected an e-mail address such as name@example.com, got {email!r}"
            )
        return cls(name, email)


def suggest_name(name: str) -> str:
    """The valid package name nearest ``name``: lowercase, runs of other characters as one
    ``_``, a letter first (``My-Arm 2`` gives ``my_arm_2``, ``6dof`` gives ``robot_6dof``)."""
    text = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
    if not text or not text[0].isalpha():
        text = f"robot_{text}".rstrip("_")
    return text


def check_package_name(name: str, where: str) -> str:
    """``name`` if it is a valid ROS package name.

    Raises:
        PackageNameError: It is not; the message suggests the nearest valid name.
    """
    if PACKAGE_NAME.fullmatch(name) is None or "__" in name or name.endswith("_"):
        raise PackageNameError(name, where, suggest_name(name))
    return name


def check_license(license_id: str) -> str:
    """``license_id`` stripped, if it is a licence name.

    Raises:
        Ros2Error: It is empty, or holds a line break.
    """
    text = license_id.strip()
    if not text or "\n" in text or "\r" in text:
        raise Ros2Error(
            f"--license: expected a licence name (SPDX, e.g. Apache-2.0), got {license_id!r}"
        )
    return text


def package_xml(
    name: str,
    description: str,
    maintainer: Maintainer,
    license_id: str,
    exec_depends: Sequence[str],
) -> str:
    """The text of ``package.xml`` (format 3)."""
    check_license(license_id)
    root = ET.Element("package", {"format": "3"})
    ET.SubElement(root, "name").text = name
    ET.SubElement(root, "version").text = VERSION
    ET.SubElement(root, "description").text = " ".join(description.split())
    ET.SubElement(root, "maintainer", {"email": maintainer.email}).text = maintainer.name
    ET.SubElement(root, "license").text = license_id.strip()
    ET.SubElement(root, "buildtool_depend").text = "ament_cmake"
    for dep in sorted(exec_depends):
        ET.SubElement(root, "exec_depend").text = dep
    export = ET.SubElement(root, "export")
    ET.SubElement(export, "build_type").text = "ament_cmake"
    ET.indent(root, "  ")
    return (
        '<?xml version="1.0"?>\n'
        '<?xml-model href="http://download.ros.org/schema/package_format3.xsd" '
        'schematypens="http://www.w3.org/2001/XMLSchema"?>\n'
        + str(ET.tostring(root, encoding="unicode"))
        + "\n"
    )


def cmakelists(name: str, folders: Sequence[str]) -> str:
    """The text of ``CMakeLists.txt``: install ``folders`` into ``share/<name>``."""
    return (
        "cmake_minimum_required(VERSION 3.8)\n"
        f"project({name})\n"
        "\n"
        "find_package(ament_cmake REQUIRED)\n"
        "\n"
        f"install(DIRECTORY {' '.join(folders)}\n"
        "  DESTINATION share/${PROJECT_NAME})\n"
        "\n"
        "ament_package()\n"
    )
