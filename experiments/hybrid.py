"""Hybrid operation on the hinge-then-slide compound: the switch from start to finish.

Runs the built-in ``hinge-then-slide`` (a 60 deg hinge, a latch, a 0.12 m slide) in hybrid
mode with the scripted assisted operator, and the same scenario auto-only and
manual-only (assisted operator). Phases are the arc-length ranges between the hybrid
run's switch transitions (start, hinge, latch, slide, stop); each run's metrics are
computed over the same ranges. Writes ``experiments/figures/hybrid.png`` (force and
active source over time) and prints the markdown table.

``python experiments/hybrid.py``
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import itertools

import matplotlib.pyplot as plt
import numpy as np

from predforce.scenario import load_scenario
from predforce.simulation import RunResult, simulate

FIGURE = Path(__file__).resolve().parent / "figures" / "hybrid.png"
PHASES = ("start (manual)", "hinge (shared)", "latch (manual)", "slide (shared)", "stop (manual)")


def _phase_metrics(result: RunResult, lo: float, hi: float, last: bool) -> str:
    log = result.log
    s = log.column("s")
    rows = (s >= lo) & ((s <= hi) if last else (s < hi))
    if not rows.any():
        return "n/a"
    force = log.table.vector("f")[rows]
    tangent = result.true_path.tangents(s[rows])
    along = np.einsum("ij,ij->i", force, tangent)
    normal = np.linalg.norm(force - along[:, None] * tangent, axis=1)
    fd = result.scenario.target_force_n
    t = log.column("t")[rows]
    return (
        f"{np.sqrt(np.mean(normal**2)) / fd:.3f} / {np.abs(force).max():.1f} / {t[-1] - t[0]:.2f}"
    )


def main() -> None:
    """Run the three modes, print the table, write the figure."""
    base = load_scenario("hinge-then-slide")
    runs = {mode: simulate(base.with_overrides(mode=mode)) for mode in ("hybrid", "auto", "manual")}
    hybrid = runs["hybrid"]
    transitions = hybrid.metrics["switch_transitions"]
    t = hybrid.log.column("t")
    s = hybrid.log.column("s")
    cut_s = [float(np.interp(tr["t_s"], t, s)) for tr in transitions]
    bounds = [0.0, *cut_s, float(hybrid.true_path.length_m)]
    print("switch transitions:")
    for tr in transitions:
        print(f"  t = {tr['t_s']:.2f} s -> {tr['state']} ({tr['source']}): {tr['cause']}")
    header = "| run | " + " | ".join(
        f"{name}, s {lo:.3f}-{hi:.3f} m"
        for name, lo, hi in zip(PHASES, bounds, bounds[1:], strict=False)
    )
    print("\nnormal_force_ratio (RMS normal / |Fd|) / peak |F_axis| [N] / time [s], by phase\n")
    print(header + " | completed | total time [s] |")
    print("|---" * (len(bounds) + 2) + "|")
    for mode, result in runs.items():
        cells = [
            _phase_metrics(result, lo, hi, k == len(bounds) - 2)
            for k, (lo, hi) in enumerate(itertools.pairwise(bounds))
        ]
        m = result.metrics
        print(
            f"| {mode} | "
            + " | ".join(cells)
            + f" | {'yes' if m['completed'] else 'no'} | {m['duration_s']:.2f} |"
        )
    fig, (ax_f, ax_m) = plt.subplots(2, 1, sharex=True, figsize=(9, 5), height_ratios=(3, 1))
    force = hybrid.log.table.vector("f")
    tangent = hybrid.true_path.tangents(s)
    along = np.einsum("ij,ij->i", force, tangent)
    normal = np.linalg.norm(force - along[:, None] * tangent, axis=1)
    ax_f.plot(t, along, label="force along the path [N]")
    ax_f.plot(t, normal, label="force across the path [N]")
    ax_f.axhline(base.target_force_n, color="k", lw=0.5, ls="--")
    for tr in transitions:
        ax_f.axvline(tr["t_s"], color="grey", lw=0.5)
        ax_f.annotate(tr["state"], (tr["t_s"], 12.0), rotation=90, fontsize=7, va="bottom")
    ax_f.set_ylabel("force [N]")
    ax_f.legend(loc="center left", fontsize=8)
    ax_f.set_title("hinge-then-slide, hybrid mode (scripted assisted operator)")
    codes = {"manual": 0, "shared": 1, "auto": 2}
    ax_m.step(t, [codes[m] for m in hybrid.log.modes], where="post")
    ax_m.set_yticks(list(codes.values()), list(codes))
    ax_m.set_xlabel("t [s]")
    ax_m.set_ylabel("source")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=120)
    print(f"\nwrote {FIGURE}")


if __name__ == "__main__":
    main()
