"""The arm's URDF made readable by MuJoCo, from the same file Pinocchio parsed.

MuJoCo cannot read Collada meshes and takes every URDF joint as it is, so the text is
prepared: the ``<visual>`` elements go (the viewer draws its own), a sibling
``<name>_collision.urdf`` (primitive collision shapes, same kinematics and inertias) is
used where the model ships one, collisions on ``.dae`` meshes are dropped, ``package://``
paths become absolute, the joints the controller's model locks become fixed, and the
compiler keeps fixed links as bodies (the wrist sensor sits between two of them).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

from predforce.errors import ConfigError
from predforce.robots.arm import Robot

_COMPILER = {
    "discardvisual": "true",
    "fusestatic": "false",
    "balanceinertia": "true",
    "strippath": "false",
}


def mujoco_urdf_source(robot: Robot) -> str:
    """The URDF file the MuJoCo scene reads: the primitive-collision sibling if any."""
    if not robot.urdf_path:
        raise ConfigError("robot", robot.name, "the mujoco world needs an arm built from a URDF")
    stem, ext = os.path.splitext(robot.urdf_path)
    sibling = f"{stem}_collision{ext}"
    return sibling if os.path.isfile(sibling) else robot.urdf_path


def mujoco_urdf_text(robot: Robot) -> str:
    """The prepared URDF text (see the module doc) of ``robot``'s model file."""
    tree = ET.parse(mujoco_urdf_source(robot))
    root = tree.getroot()
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            mesh = collision.find("geometry/mesh")
            if mesh is not None and mesh.get("filename", "").lower().endswith(".dae"):
                link.remove(collision)
    for mesh in root.iter("mesh"):
        mesh.set("filename", _resolve(mesh.get("filename", ""), robot.package_dir))
    kept = set(robot.model.names[1:])
    for joint in root.iter("joint"):
        if joint.get("type") != "fixed" and joint.get("name") not in kept:
            joint.set("type", "fixed")  # a joint the controller's model locks
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", _COMPILER)
    return ET.tostring(root, encoding="unicode")


def _resolve(filename: str, package_dir: str) -> str:
    """``package://pkg/rel`` -> ``<package_dir>/pkg/rel``; other names unchanged."""
    prefix = "package://"
    if filename.startswith(prefix):
        return os.path.join(package_dir, filename[len(prefix) :])
    return filename
