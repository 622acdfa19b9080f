"""A self-contained HTML replay of a recorded run (no server needed to view it).

The scene is drawn into a recording meshcat window, the run's cycles are sampled at
``fps`` frames per simulated second into a ``meshcat.animation.Animation``, and the
recorded commands are embedded with meshcat's viewer script in one HTML file: the same
format as ``Visualizer.static_html()``, without starting a server. Text readouts are
static in a replay (an animation can move objects but not rewrite text).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Protocol

import meshcat
import numpy as np
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

from predforce.errors import ConfigError
from predforce.runlog import read_log_table
from predforce.scenario import scenario_from_dict
from predforce.viz.cycle_state import CycleState
from predforce.viz.scene import Scene

REPLAY_FPS = 30

_HTML = """<!DOCTYPE html>
<html>
<head><meta charset=utf-8><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
</style></head>
<body><div id="meshcat-pane"></div>
<script>{script}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
</script>
</body>
</html>
"""


class _MeshcatCommand(Protocol):
    """A meshcat command object (``SetObject``, ``SetTransform``, ...)."""

    def lower(self) -> dict[str, Any]:
        """The command as the plain data meshcat packs."""


class RecordingWindow:
    """A meshcat window that keeps the packed commands instead of sending them."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: _MeshcatCommand) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        self.commands.append(umsgpack.packb(command.lower()))

    def html(self, title: str) -> str:
        """The standalone page replaying every recorded command in order."""
        script = (Path(VIEWER_ROOT) / "main.min.js").read_text()
        commands = "".join(create_command(c) for c in self.commands)
        return _HTML.format(title=title, script=script, commands=commands)


def states_from_log(run_dir: Path) -> list[CycleState]:
    """Every cycle of ``run_dir/log.csv`` as :class:`CycleState` rows."""
    log, modes = read_log_table(run_dir / "log.csv")
    p_act, p_cmd, p_target = log.vector("pt"), log.vector("pc"), log.vector("pd")
    force, tangent, torque = log.vector("f"), log.vector("tan"), log.vector("torque")
    q, t, s = log.joints, log["t"], log["s"]
    return [
        CycleState(
            float(t[k]),
            float(s[k]),
            p_act[k],
            p_cmd[k],
            p_target[k],
            force[k],
            torque[k],
            tangent[k],
            q[k],
            modes[k],
        )
        for k in range(len(modes))
    ]


def write_replay(run_dir: Path, html_file: Path, fps: int = REPLAY_FPS) -> Path:
    """Write the HTML replay of the run in ``run_dir`` (scenario.json + log.csv)."""
    run_dir = Path(run_dir)
    try:
        scenario = scenario_from_dict(json.loads((run_dir / "scenario.json").read_text()))
        states = states_from_log(run_dir)
    except (OSError, KeyError, ValueError) as error:
        raise ConfigError("run_dir", str(run_dir), f"not a readable run folder: {error}") from None
    if not states:
        raise ConfigError("run_dir", str(run_dir), "log.csv has no cycles")
    scene = Scene.for_scenario(scenario)
    window = RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene.draw(vis)
    scene.draw_travelled(vis, np.array([state.p_act for state in states]))
    scene.update(vis, states[-1])
    animation = Animation(default_framerate=fps)
    times = np.array([state.t_s for state in states])
    frame_times = np.arange(0.0, times[-1] + 0.5 / fps, 1.0 / fps)
    indices = np.minimum(np.searchsorted(times, frame_times), len(states) - 1)
    for frame, k in enumerate(indices):
        scene.update(animation.at_frame(vis, frame), states[k], readouts=False)
    vis.set_animation(animation, play=True, repetitions=1)
    html_file = Path(html_file)
    html_file.parent.mkdir(parents=True, exist_ok=True)
    html_file.write_text(window.html(f"predforce replay: {scenario.name}"))
    return html_file
