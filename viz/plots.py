"""Static plots of a run (matplotlib, headless): forces along/across the path and progress."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from predforce.metrics import split_forces
from predforce.robots.paths import ConstraintPath

# Okabe-Ito colours: distinguishable with the common colour-vision deficiencies.
ALONG_COLOUR = "#0072B2"
ACROSS_COLOUR = "#D55E00"
TARGET_COLOUR = "#000000"
PATH_COLOUR = "#009E73"


def plot_run(
    path: ConstraintPath,
    t_s: np.ndarray,
    s_m: np.ndarray,
    force_n: np.ndarray,
    target_force_n: float,
    p_act: np.ndarray,
    out_file: Path,
    title: str = "",
) -> Path:
    """Write a three-panel PNG: force along/across the true path, progress, path travelled."""
    split = split_forces(path, s_m, force_n)
    fig = plt.figure(figsize=(12, 4.2), layout="constrained")
    ax_force = fig.add_subplot(1, 3, 1)
    ax_force.plot(t_s, split.tangential_n, color=ALONG_COLOUR, label="along path  $F_t$")
    ax_force.plot(t_s, split.normal_n, color=ACROSS_COLOUR, ls="--", label="across path  $F_n$")
    ax_force.axhline(target_force_n, color=TARGET_COLOUR, lw=0.8, ls=":", label="target $|F_d|$")
    ax_force.set_xlabel("time [s]")
    ax_force.set_ylabel("force [N]")
    ax_force.set_title("applied force on the true tangent")
    ax_force.legend(loc="best", fontsize=8)
    ax_force.grid(alpha=0.3)

    ax_s = fig.add_subplot(1, 3, 2)
    ax_s.plot(t_s, 100.0 * s_m / path.length_m, color=PATH_COLOUR)
    ax_s.axhline(99.0, color=TARGET_COLOUR, lw=0.8, ls=":")
    ax_s.set_xlabel("time [s]")
    ax_s.set_ylabel("progress s / L [%]")
    ax_s.set_title(f"path travelled (L = {path.length_m:.3f} m)")
    ax_s.grid(alpha=0.3)

    ax_3d = fig.add_subplot(1, 3, 3, projection="3d")
    ghost = path.points(np.linspace(0.0, path.length_m, 200))
    ax_3d.plot(*p_act.T, color=PATH_COLOUR, lw=3, label="point of action")
    ax_3d.plot(*ghost.T, color="#000000", lw=0.8, ls="--", label="true path")
    ax_3d.scatter(*p_act[0], color=PATH_COLOUR, marker="o", s=20)
    centre = 0.5 * (ghost.max(axis=0) + ghost.min(axis=0))
    half = 0.5 * max(float(np.ptp(ghost, axis=0).max()), 1e-3)
    for setter, c in zip((ax_3d.set_xlim, ax_3d.set_ylim, ax_3d.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax_3d.set_box_aspect((1.0, 1.0, 1.0))
    ax_3d.set_xlabel("x [m]")
    ax_3d.set_ylabel("y [m]")
    ax_3d.set_zlabel("z [m]")
    ax_3d.set_title("path (robot base frame)")
    ax_3d.legend(loc="upper left", fontsize=8)
    if title:
        fig.suptitle(title)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_file, dpi=110)
    plt.close(fig)
    return out_file
