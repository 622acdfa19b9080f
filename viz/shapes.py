"""Small meshcat building blocks: colours, arrows, text planes and poses.

Colours are Okabe-Ito (distinguishable with the common colour-vision deficiencies).
An arrow is a unit-length cylinder and cone along its node's +Y axis; :func:`set_arrow`
poses and scales it. Poses go through :func:`set_pose`, which writes the same thing to a
live visualizer (a scaled 4x4 transform) and to a frame of a ``meshcat.animation``
(position and quaternion tracks plus a ``scale`` track).
"""

from __future__ import annotations

from typing import Any, Protocol

import meshcat.geometry as g
import numpy as np
from meshcat.animation import AnimationFrameVisualizer
from meshcat_shapes.textarea import Plane, TextTexture

OKABE_ITO = {
    "black": 0x000000,
    "orange": 0xE69F00,
    "sky_blue": 0x56B4E9,
    "bluish_green": 0x009E73,
    "yellow": 0xF0E442,
    "blue": 0x0072B2,
    "vermillion": 0xD55E00,
    "reddish_purple": 0xCC79A7,
}



class SceneNode(Protocol):
    """A node of a meshcat scene tree: a live ``meshcat.Visualizer`` (or a child of one,
    ``vis["a/b"]``) or a frame of a ``meshcat.animation`` (``AnimationFrameVisualizer``)."""

    def __getitem__(self, path: str) -> SceneNode: ...

    def set_object(self, geometry: Any, material: Any = None) -> Any: ...

    def set_transform(self, matrix: np.ndarray) -> Any: ...

    def set_property(self, key: str, *values: Any) -> Any: ...


ARROW_HEAD_FRACTION = 0.3
"""Fraction of an arrow's length taken by its cone."""

ARROW_RADIUS_FRACTION = 0.05
"""Shaft radius / length (the cone's base radius is twice that)."""


def material(colour: int, lit: bool = True, opacity: float = 1.0) -> g.Material:
    """A Lambert (lit) or basic (unlit, exact colour on screen) material."""
    kind = g.MeshLambertMaterial if lit else g.MeshBasicMaterial
    return kind(color=colour, opacity=opacity, transparent=opacity < 1.0)


def add_arrow(node: SceneNode, colour: int, lit: bool = True, opacity: float = 1.0) -> None:
    """Draw a unit arrow from the node's origin along its +Y axis."""
    head = ARROW_HEAD_FRACTION
    radius = ARROW_RADIUS_FRACTION * (1.6 if opacity < 1.0 else 1.0)  # a translucent sheath
    shaft = 1.0 - head
    mat = material(colour, lit, opacity)
    node["shaft"].set_object(g.Cylinder(shaft, radius), mat)
    node["shaft"].set_transform(translation(np.array([0.0, 0.5 * shaft, 0.0])))
    node["head"].set_object(g.Cylinder(head, radiusTop=0.0, radiusBottom=2.0 * radius), mat)
    node["head"].set_transform(translation(np.array([0.0, shaft + 0.5 * head, 0.0])))


def add_text(node: SceneNode, text: str, width_m: float, height_m: float) -> None:
    """A one-line text plane (black, unlit) in the node's XY plane, facing +Z."""
    texture = TextTexture(text, font_size=48)
    text_material = g.MeshBasicMaterial(map=texture, transparent=True, alphaTest=0.3)
    node.set_object(g.Mesh(Plane(width=width_m, height=height_m), text_material))


def translation(p: np.ndarray) -> np.ndarray:
    """4x4 transform that translates by ``p``."""
    T = np.eye(4)
    T[:3, 3] = p
    return T


def rotation_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation whose +Y axis is the unit ``direction`` (identity for a zero vector)."""
    norm = float(np.linalg.norm(direction))
    if norm < 1e-12:
        return np.eye(3)
    y = direction / norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    return np.column_stack([x, y, np.cross(x, y)])


def set_pose(node: SceneNode, transform: np.ndarray, scale: float = 1.0) -> None:
    """Set a node's rigid pose and uniform scale, live or in an animation frame."""
    if isinstance(node, AnimationFrameVisualizer):
        node.set_transform(transform)
        node.set_property("scale", "vector3", [scale] * 3)
        return
    scaled = transform.copy()
    scaled[:3, :3] *= scale
    node.set_transform(scaled)


def set_arrow(node: SceneNode, origin: np.ndarray, vector: np.ndarray) -> None:
    """Pose an :func:`add_arrow` arrow from ``origin`` to ``origin + vector`` [m]."""
    T = translation(origin)
    T[:3, :3] = rotation_y_to(vector)
    set_pose(node, T, max(float(np.linalg.norm(vector)), 1e-9))
