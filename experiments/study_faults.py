"""Study 6, faults: each injected fault on the default hinged panel, in auto, hybrid and manual.

Every fault of ``Scenario.faults`` (and the link and plant faults) on the default task
(Panda, hinged panel; the singular start on a UR5, whose wrist singularity is exact), in
the three operating modes with the safety supervisor on, as a user runs them. Prints one
table (rows: faults; per mode: completed and time, normal_force_ratio, peak force; then
what the guard and the supervisor did in auto) and writes ``table.md``/``table.csv`` and
``faults.png`` (|F| over time in auto, the fault's window shaded). 33 runs; about 2
minutes on 2 cores.

    python experiments/study_faults.py [--out results/study_faults]
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from tqdm import tqdm

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from _common import study_arguments, write_table

from predforce.errors import ConfigError
from predforce.scenario import load_scenario
from predforce.simulation import RunResult, simulate
from predforce.worlds.start_configs import conditioning

MODES = ("auto", "hybrid", "manual")
WINDOW_S = (2.0, 3.0)
"""When the timed faults (frozen stream, unplugged device) act [s]."""
CASES: dict[str, dict[str, Any]] = {
    "none": {},
    "outliers 5 %, 5 cm": {"faults": {"outlier_rate": 0.05}},
    "NaN samples 5 %": {"faults": {"nan_rate": 0.05}},
    "noise 0.5 mm + outliers 5 %": {
        "measurement_noise_m": 0.0005,
        "faults": {"outlier_rate": 0.05},
    },
    "round trip 20 ms, jitter 20 ms, loss 20 %": {
        "delay_s": 0.01,
        "delay_jitter_s": 0.02,
        "packet_loss": 0.2,
    },
    "frozen stream (stuck driver) 2-3 s": {
        "faults": {"freeze_at_s": WINDOW_S[0], "freeze_for_s": WINDOW_S[1] - WINDOW_S[0]}
    },
    "frozen value (noisy sensor) 2-3 s": {
        "measurement_noise_m": 0.0005,
        "faults": {
            "freeze_at_s": WINDOW_S[0],
            "freeze_for_s": WINDOW_S[1] - WINDOW_S[0],
            "freeze_kind": "value",
        },
    },
    "jammed truss at s = 0.2 m": {"jam_at_s_m": 0.2},
    "singular start (UR5)": {"robot": "ur5", "faults": {"start": "singular"}},
    "start 0.05 rad outside a joint limit": {"faults": {"start": "outside-limits"}},
    "device unplugged 2-3 s": {
        "faults": {"device_disconnect_at_s": WINDOW_S[0], "device_reconnect_at_s": WINDOW_S[1]}
    },
}
TIMED = {"frozen stream (stuck driver) 2-3 s", "frozen value (noisy sensor) 2-3 s"}


def run_case(mode: str, overrides: Mapping[str, Any]) -> RunResult | str:
    """The run, or why there is none."""
    if mode == "auto" and "device_disconnect_at_s" in overrides.get("faults", {}):
        return "no device in auto"
    try:
        return simulate(load_scenario("hinge-panel").with_overrides(mode=mode, **overrides))
    except ConfigError as error:
        return f"rejected: {error}"


def cell(result: RunResult | str) -> str:
    """'done 7.6 s, 0.0012, 10.0 N' (or why not)."""
    if isinstance(result, str):
        return result
    m = result.metrics
    done = f"done {m['duration_s']:.1f} s" if m["completed"] else f"{m['progress']:.0%}"
    ratio = "n/a" if m["normal_force_ratio"] is None else f"{m['normal_force_ratio']:.3g}"
    return f"{done}, {ratio}, {m['peak_force_n']:.3g} N"


def reaction(result: RunResult | str) -> str:
    """What the guard and the supervisor did."""
    if isinstance(result, str):
        return ""
    m = result.metrics
    parts = [f"{n} {reason}" for reason, n in m["measurement_rejected"].items()]
    if m["stale_hold_cycles"]:
        parts.append(f"held {m['stale_hold_cycles']} cycles")
    causes = [event["cause"] for event in m.get("supervisor_events", [])]
    parts += [f"supervisor {cause}" for cause in dict.fromkeys(causes)]
    if m["packets_lost"]:
        parts.append(f"{m['packets_lost']} packets lost")
    robot = result.robot
    q = result.log.table.joints
    outside = np.any((q < robot.q_min) | (q > robot.q_max), axis=1)
    if outside[0]:
        parts.append(f"joint back inside its limits after {np.argmin(outside) * 1e-3:.2f} s")
    if result.scenario.faults.start == "singular":
        parts.append(f"start conditioning {conditioning(robot, q[0]):.0e}")
    return "; ".join(parts) or "none needed"


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0], "study_faults").parse_args()
    results: dict[tuple[str, str], RunResult | str] = {}
    jobs = [(case, mode) for case in CASES for mode in MODES]
    for case, mode in tqdm(jobs, desc="fault runs", unit="run"):
        results[(case, mode)] = run_case(mode, CASES[case])
    headers = [
        "fault",
        *(f"{mode}: done, normal ratio, peak" for mode in MODES),
        "reaction (auto; hybrid for the device)",
    ]
    rows = [
        [
            case,
            *(cell(results[(case, mode)]) for mode in MODES),
            reaction(results[(case, "auto")]) or reaction(results[(case, "hybrid")]),
        ]
        for case in CASES
    ]
    table = write_table(args.out, "table", headers, rows)
    print(table)
    plot(results, args.out / "faults.png")
    print(f"wrote {args.out}/table.md, table.csv, faults.png")


def plot(results: Mapping[tuple[str, str], RunResult | str], path: Path) -> None:
    """|F| over time in auto (hybrid for the device), one panel per fault."""
    fig, axes = plt.subplots(4, 3, figsize=(13, 11), sharex=True, sharey=True)
    for ax, case in zip(axes.flat, CASES, strict=False):
        mode = "hybrid" if "device" in case else "auto"
        result = results[(case, mode)]
        ax.set_title(f"{case} ({mode})", fontsize=9)
        if isinstance(result, str):
            ax.text(0.5, 0.5, result, ha="center", va="center", transform=ax.transAxes)
            continue
        table = result.log.table
        ax.plot(table["t"], np.linalg.norm(table.vector("f"), axis=1), color="#0072B2", lw=1)
        if case in TIMED or "device" in case:
            ax.axvspan(*WINDOW_S, color="#E69F00", alpha=0.25, lw=0)
        ax.axhline(20.0, color="#D55E00", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(CASES) :]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    for ax in axes[:, 0]:
        ax.set_ylabel("|F| [N]")
    fig.suptitle("Faults on the hinged panel: |F| (blue), supervisor limit (dashed), fault window")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
