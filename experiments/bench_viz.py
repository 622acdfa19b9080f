"""Control-cycle time with the live meshcat viewer on vs off (one script, same scenario).

Runs the default scenario twice, once with a timing-only observer and once with
:class:`predforce.viz.live.LiveSession` streaming (server + drawing process, optionally
a headless Chromium showing the page), and prints the median and 90th percentile of
the wall time between consecutive cycles, and the ratio on/off (target: within 10%).

    python experiments/bench_viz.py [--duration-s 6] [--browser]
"""

from __future__ import annotations

import argparse
import shutil
import time
from collections.abc import Callable

import numpy as np

from predforce.scenario import load_scenario
from predforce.simulation import simulate
from predforce.viz.cycle_state import CycleState
from predforce.viz.live import LiveSession


def _timed(inner: Callable[[CycleState], None] | None) -> tuple[Callable, list[float]]:
    stamps: list[float] = []

    def observer(state: CycleState) -> None:
        stamps.append(time.perf_counter())
        if inner is not None:
            inner(state)

    return observer, stamps


def _cycle_ms(stamps: list[float]) -> np.ndarray:
    return 1e3 * np.diff(np.array(stamps))[10:]  # skip the first cycles (warm-up)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=6.0)
    parser.add_argument("--browser", action="store_true", help="attach headless chromium")
    args = parser.parse_args()
    scenario = load_scenario("hinge-panel").with_overrides(duration_s=args.duration_s)

    observer, off = _timed(None)
    simulate(scenario, observer=observer)
    with LiveSession(scenario) as live:
        browser = _open_browser(live.web_url) if args.browser else None
        try:
            observer, on = _timed(live.observe)
            simulate(scenario, observer=observer)
        finally:
            if browser is not None:
                browser()
    rows = {"viz off": _cycle_ms(off), "viz on": _cycle_ms(on)}
    print(f"{'':<8} {'cycles':>7} {'median [ms]':>12} {'p90 [ms]':>9}")
    for name, ms in rows.items():
        print(f"{name:<8} {len(ms):>7} {np.median(ms):>12.4f} {np.percentile(ms, 90):>9.4f}")
    ratio = np.median(rows["viz on"]) / np.median(rows["viz off"])
    print(f"median cycle time on / off: {ratio:.3f} (target <= 1.10)")


def _open_browser(url: str) -> Callable[[], None]:
    """Show the page in headless chromium (playwright); return a function that closes it."""
    from playwright.sync_api import sync_playwright

    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader"]
    playwright = sync_playwright().start()
    chromium = playwright.chromium.launch(
        executable_path=shutil.which("chromium"), headless=True, args=flags
    )
    page = chromium.new_page()
    page.goto(url, timeout=30_000)
    page.wait_for_function("typeof viewer !== 'undefined'", timeout=30_000)

    def close() -> None:
        chromium.close()
        playwright.stop()

    return close


if __name__ == "__main__":
    main()
