"""A live meshcat session for :func:`predforce.simulation.simulate`.

The control loop only calls :meth:`LiveSession.observe`: it keeps the latest state and,
at most ``max_rate_hz`` times per wall-clock second, puts it on a queue (a clock read
and a compare per cycle, a non-blocking put at the frame rate). A separate drawing
process builds the scene and poses it from the queue, so meshcat's serialisation and
round trips never run inside the loop. The server binds 127.0.0.1 unless a host is
given. ``realtime=True`` paces the loop to the wall clock (for watching, not timing).
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing as mp
import os
import queue
import time
from types import TracebackType
from typing import Any

import numpy as np

from predforce.scenario import Scenario, scenario_from_dict, scenario_to_dict
from predforce.viz.cycle_state import CycleState
from predforce.viz.server import DEFAULT_HOST, MeshcatServer

MAX_RATE_HZ = 30.0
READOUT_RATE_HZ = 5.0
READY_TIMEOUT_S = 60.0
_POLL_S = 0.5


class LiveSession:
    """Stream a run to a meshcat page.

    ``with LiveSession(scenario) as live: simulate(scenario, observer=live.observe)``.

    Args:
        scenario: the scenario being run (the drawing process rebuilds its scene).
        host: address the web server listens on (127.0.0.1: this machine only).
        port: web port (None: the first free one from 7000).
        max_rate_hz: most frames sent per wall-clock second.
        realtime: sleep in :meth:`observe` so simulated time keeps up with wall time.
    """

    def __init__(
        self,
        scenario: Scenario,
        host: str = DEFAULT_HOST,
        port: int | None = None,
        max_rate_hz: float = MAX_RATE_HZ,
        realtime: bool = False,
    ) -> None:
        self.scenario = scenario
        self.server = MeshcatServer(host, port)
        self.realtime = realtime
        self._period_s = 1.0 / max_rate_hz
        self._next_send_s = 0.0
        self._wall_start_s: float | None = None
        self._latest: CycleState | None = None
        context = mp.get_context("spawn")
        self._queue: Any = context.Queue()
        self._ready = context.Event()
        self._process = context.Process(
            target=_draw_loop,
            args=(self._queue, self._ready, os.getpid(), scenario_to_dict(scenario)),
            daemon=True,
        )

    @property
    def web_url(self) -> str:
        """The page to open in a browser."""
        return self.server.web_url

    def start(self) -> LiveSession:
        """Start the server and the drawing process; return once the scene is drawn."""
        self.server.start()
        self._queue.put(self.server.zmq_url)
        self._process.start()
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not self._ready.wait(_POLL_S):
            if not self._process.is_alive() or time.monotonic() > deadline:
                self.close()
                raise RuntimeError("the meshcat drawing process did not get ready")
        return self

    def observe(self, state: CycleState) -> None:
        """Observer for ``simulate``: cheap, never blocks (unless ``realtime``)."""
        self._latest = state
        now = time.perf_counter()
        if self._wall_start_s is None:
            self._wall_start_s = now - state.t_s
        if now >= self._next_send_s:
            self._next_send_s = now + self._period_s
            self._queue.put_nowait(state)
        if self.realtime:
            lag_s = self._wall_start_s + state.t_s - now
            if lag_s > 0.0:
                time.sleep(lag_s)

    def show(self, state: CycleState) -> None:
        """Draw one state now (outside a run)."""
        self._queue.put_nowait(state)

    def close(self, timeout_s: float = 10.0) -> None:
        """Draw the last state, stop the drawing process and the server."""
        if self._process.is_alive():
            if self._latest is not None:
                self._queue.put_nowait(self._latest)
            self._queue.put_nowait(None)
            self._process.join(timeout_s)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout_s)
        self._queue.close()
        self.server.stop()

    def __enter__(self) -> LiveSession:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _draw_loop(states: Any, ready: Any, parent_pid: int, scenario: dict[str, Any]) -> None:
    """The drawing process: build the scene, then pose it from each state received."""
    import meshcat

    from predforce.viz.scene import Scene

    zmq_url = states.get(timeout=READY_TIMEOUT_S)
    scene = Scene.for_scenario(scenario_from_dict(scenario))
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL
        vis = meshcat.Visualizer(zmq_url=zmq_url)
    scene.draw(vis)
    ready.set()
    travelled: list[np.ndarray] = []
    last_readout_s = 0.0
    while True:
        try:
            batch = [states.get(timeout=_POLL_S)]
        except queue.Empty:
            if os.getppid() != parent_pid:
                return
            continue
        with contextlib.suppress(queue.Empty):
            while True:
                batch.append(states.get_nowait())
        finished = batch[-1] is None
        drawn = [state for state in batch if state is not None]
        if drawn:
            travelled.extend(state.p_act for state in drawn)
            now = time.perf_counter()
            readouts = finished or now - last_readout_s >= 1.0 / READOUT_RATE_HZ
            last_readout_s = now if readouts else last_readout_s
            scene.update(vis, drawn[-1], readouts=readouts)
            scene.draw_travelled(vis, np.array(travelled))
        if finished:
            return
