"""The assist overlay (patent fig. 4): indicator marks in the input device's own frame.

The marks are a plain function of the cycle's numbers (:func:`assist_marks`), so any
command source can feed them. With ``D = Pc - Pt`` split along the tangent ``T`` into
``Dt = (D.T) T`` and ``Dv = D - Dt``, and ``R`` the device's orientation in the world
(columns: the device axes), every mark is expressed in the device frame (``R^T v``):

=============  ==========================================  ==========================
mark           vector (world)                              meaning
=============  ==========================================  ==========================
cancel         ``-Dv``                                     move to remove the cross force
drive          ``(|Fd| / fp - D.T) T``                     move to bring the force to Fd
torque cancel  ``-tau``                                    turn to remove the torque
=============  ==========================================  ==========================

:class:`OverlayPanel` draws them on two panels (translation, rotation) beside the work,
each with the device axes, the marks as arrows (length ``min(1, |v| / ref)`` of the panel
radius) and a text readout of the magnitudes and the force.
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as g
import numpy as np

from predforce.control.rule import decompose
from predforce.viz.shapes import (
    OKABE_ITO,
    SceneNode,
    add_arrow,
    add_text,
    material,
    set_arrow,
    set_pose,
    translation,
)

PLATE_COLOUR = 0xFDF6E3
"""Colour of the panel plates (unlit: this exact colour on screen)."""

MARK_COLOURS = {
    "cancel": OKABE_ITO["vermillion"],
    "drive": OKABE_ITO["blue"],
    "torque_cancel": OKABE_ITO["reddish_purple"],
}
AXIS_COLOUR = 0x555555
MARK_RADIUS = 0.35
"""Longest mark, as a fraction of the panel size."""

PLATE_SAMPLE = (0.44, 0.3)
"""A point of each plate (x, y, in panel sizes from its mark centre) that no mark covers."""

_LINE_STEP = 0.13
_PANELS = {"translation": -0.55, "rotation": 0.55}  # x offsets, in panel sizes


@dataclass(frozen=True)
class AssistMarks:
    """The marks of one cycle, in the device frame.

    Attributes:
        cancel_m: ``-Dv`` (3,) [m].
        drive_m: ``(|Fd| / fp - D.T) T`` (3,) [m].
        torque_cancel_n_m: ``-tau`` (3,) [N m].
        force_along_n: ``fp D.T`` [N].
        force_across_n: ``fp |Dv|`` [N].
    """

    cancel_m: np.ndarray
    drive_m: np.ndarray
    torque_cancel_n_m: np.ndarray
    force_along_n: float
    force_across_n: float


def assist_marks(
    d: np.ndarray,
    tangent: np.ndarray,
    target_force_n: float,
    stiffness_n_per_m: float,
    torque_n_m: np.ndarray,
    device_rotation: np.ndarray | None = None,
) -> AssistMarks:
    """The assist marks for ``D = Pc - Pt`` [m], unit ``T``, ``|Fd|`` [N], ``fp`` [N/m].

    ``device_rotation`` is the device's orientation in the world (identity: the device
    frame is the world frame).
    """
    R = np.eye(3) if device_rotation is None else np.asarray(device_rotation, float)
    T = np.asarray(tangent, float) / np.linalg.norm(tangent)
    split = decompose(np.asarray(d, float), T)
    drive = (target_force_n / stiffness_n_per_m - split.along_m) * T
    return AssistMarks(
        cancel_m=R.T @ -split.d_cross,
        drive_m=R.T @ drive,
        torque_cancel_n_m=R.T @ -np.asarray(torque_n_m, float),
        force_along_n=stiffness_n_per_m * split.along_m,
        force_across_n=stiffness_n_per_m * float(np.linalg.norm(split.d_cross)),
    )


class OverlayPanel:
    """Two panels beside the work, facing the camera, drawn under ``path`` of a visualizer.

    Args:
        path: node path of the overlay (relative to the visualizer root).
        center: centre of the overlay in the scene [m], (3,).
        facing: panel orientation in the scene (columns: right, up, toward the camera).
        size_m: edge of one panel's mark area [m].
        drive_ref_m: translation mark length that fills the panel radius [m] (|Fd|/fp).
        torque_ref_n_m: torque mark that fills the panel radius [N m].
        device_rotation: device orientation in the scene (identity: the world frame).
    """

    def __init__(
        self,
        path: str,
        center: np.ndarray,
        facing: np.ndarray,
        size_m: float,
        drive_ref_m: float,
        torque_ref_n_m: float,
        device_rotation: np.ndarray | None = None,
    ) -> None:
        self.path = path
        self.center = np.asarray(center, float)
        self.facing = np.asarray(facing, float)
        self.size_m = size_m
        self.drive_ref_m = drive_ref_m
        self.torque_ref_n_m = torque_ref_n_m
        self.device_rotation = np.eye(3) if device_rotation is None else device_rotation

    def draw(self, vis: SceneNode) -> None:
        """Draw the static parts: plates, device axes, titles, empty marks."""
        s = self.size_m
        root = vis[self.path]
        T = translation(self.center)
        T[:3, :3] = self.facing
        root.set_transform(T)
        device_in_panel = self.facing.T @ self.device_rotation
        for name, x in _PANELS.items():
            panel = root[name]
            panel.set_transform(translation(np.array([x * s, 0.0, 0.0])))
            panel["plate"].set_object(
                g.Box([s, 1.5 * s, 0.004 * s]), material(PLATE_COLOUR, lit=False)
            )
            panel["plate"].set_transform(translation(np.array([0.0, -0.22 * s, -0.3 * s])))
            add_text(panel["title"], name, s, s)
            panel["title"].set_transform(translation(np.array([0.0, 0.45 * s, -0.28 * s])))
            device = panel["device"]
            D = np.eye(4)
            D[:3, :3] = device_in_panel
            device.set_transform(D)
            for axis, label in enumerate("xyz"):
                direction = np.eye(3)[axis] * 0.3 * s
                node = device[f"axis_{label}"]
                add_arrow(node, AXIS_COLOUR, lit=False)
                set_arrow(node, np.zeros(3), direction)
                tip = device_in_panel @ (direction * 1.25)
                add_text(panel[f"label_{label}"], label, 0.4 * s, 0.4 * s)
                panel[f"label_{label}"].set_transform(translation(tip))
        for mark, colour in MARK_COLOURS.items():
            panel_name = "rotation" if mark == "torque_cancel" else "translation"
            add_arrow(root[panel_name]["device"][mark], colour, lit=False)

    def update(self, vis: SceneNode, marks: AssistMarks, readouts: bool = True) -> None:
        """Pose the marks (live visualizer or animation frame); rewrite the readouts."""
        root = vis[self.path]
        radius = MARK_RADIUS * self.size_m
        vectors = {
            "cancel": (marks.cancel_m, self.drive_ref_m),
            "drive": (marks.drive_m, self.drive_ref_m),
            "torque_cancel": (marks.torque_cancel_n_m, self.torque_ref_n_m),
        }
        for mark, (vector, ref) in vectors.items():
            panel_name = "rotation" if mark == "torque_cancel" else "translation"
            norm = float(np.linalg.norm(vector))
            length = radius * min(1.0, norm / ref)
            direction = vector / norm if norm > 0.0 else np.zeros(3)
            set_arrow(root[panel_name]["device"][mark], np.zeros(3), length * direction)
        if readouts:
            self._readouts(root, marks)

    def _readouts(self, root: SceneNode, marks: AssistMarks) -> None:
        lines = {
            "translation": (
                f"F along {marks.force_along_n:6.2f} N",
                f"across {marks.force_across_n:7.3f} N",
                f"cancel {1e3 * np.linalg.norm(marks.cancel_m):6.3f} mm",
                f"drive {1e3 * np.linalg.norm(marks.drive_m):7.3f} mm",
            ),
            "rotation": (f"cancel {np.linalg.norm(marks.torque_cancel_n_m):6.3f} Nm",),
        }
        s = self.size_m
        for name, texts in lines.items():
            for i, text in enumerate(texts):
                node = root[name][f"line_{i}"]
                add_text(node, text, s, s)
                y = (-0.5 - _LINE_STEP * i) * s
                set_pose(node, translation(np.array([0.0, y, -0.28 * s])))
