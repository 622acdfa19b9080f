"""Constraint paths: the curves the point of action is forced to follow.

One path per module (hinge, slide, screw, polyline, spline, compound), a shared
abstract base in :mod:`.path`, and :func:`path_from_spec` to build one from a
scenario mapping.
"""

from __future__ import annotations

from predforce.robots.paths.compound import CompoundPath
from predforce.robots.paths.factory import PATH_TYPES, path_from_spec
from predforce.robots.paths.hinge import HingePath
from predforce.robots.paths.path import ConstraintPath
from predforce.robots.paths.polyline import PolylinePath
from predforce.robots.paths.screw import ScrewPath
from predforce.robots.paths.slide import SlidePath
from predforce.robots.paths.spline import SplinePath

__all__ = [
    "PATH_TYPES",
    "CompoundPath",
    "ConstraintPath",
    "HingePath",
    "PolylinePath",
    "ScrewPath",
    "SlidePath",
    "SplinePath",
    "path_from_spec",
]
