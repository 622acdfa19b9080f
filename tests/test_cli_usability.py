"""A new user's first hour with the CLI: the help and its defaults, --version and
``python -m predforce``, ``--set`` for any scenario field, one-line errors for a missing QP
back-end, the progress bar at an early completion, and the summary of operated runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from predforce.cli import OVERRIDE_OPTIONS, format_summary, main
from predforce.control.qp.solvers import make_solver
from predforce.errors import ConfigError
from predforce.robots.arm import ROBOT_NAMES
from predforce.scenario import Scenario, load_scenario, scenario_from_dict, scenario_to_dict
from predforce.simulation import simulate

SHORT = ["--duration-s", "0.05", "--no-plot", "--quiet"]
"""A run of 50 cycles: enough for scenario.json and metrics.json."""


def _help(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--help"])
    assert exit_info.value.code == 0
    return " ".join(capsys.readouterr().out.split())  # unwrapped


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") == 1, err
    return err


def test_delay_compensation_help_gives_the_real_default(
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = _help(capsys, "run")
    assert Scenario.__dataclass_fields__["delay_compensation"].default is False
    assert "look ahead (default: the scenario's delay_compensation, else off)" in text
    assert "(default on)" not in text


def test_help_shows_each_default_from_the_scenario_dataclass(
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = _help(capsys, "run")
    for field in OVERRIDE_OPTIONS:
        default = Scenario.__dataclass_fields__[field].default
        shown = ("on" if default else "off") if isinstance(default, bool) else default
        assert f"(default: the scenario's {field}, else {shown})" in text, field
    assert "--out OUT output folder (default: runs/latest)" in text
    assert "(default: 127.0.0.1)" in text
    assert "(default: None)" not in text and "(default: False)" not in text


def test_robot_help_lists_the_presets_and_the_mapping_form(
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = _help(capsys, "run")
    assert f"a preset ({', '.join(ROBOT_NAMES)})" in text
    assert "robot: mapping" in text and "z1-hinge.yaml" in text


def test_every_subcommand_help_uses_the_defaults_formatter(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert "(default: all cores)" in _help(capsys, "sweep")  # explicit text kept as is
    assert "(default: None)" not in _help(capsys, "sweep")


def test_a_help_that_names_its_default_is_left_alone() -> None:
    from predforce.cli import _Parser

    parser = _Parser(prog="x")
    parser.add_argument("--out", default="x.png", help="the PNG to write (x.png)")
    parser.add_argument("--jobs", default=4, help="workers (default: all cores)")
    parser.add_argument("--host", default="h", help="address")
    text = " ".join(parser.format_help().split())
    assert "(x.png) (default" not in text and "cores) (default" not in text
    assert "address (default: h)" in text


def test_version_option(capsys: pytest.CaptureFixture[str]) -> None:
    import importlib.metadata

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == (
        f"predforce {importlib.metadata.version('predforce')}"
    )


def test_python_m_predforce_version() -> None:
    completed = subprocess.run(
        [sys.executable, "-m", "predforce", "--version"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert completed.stdout.startswith("predforce ")


def test_set_reaches_any_field_and_nested_ones(tmp_path: Path) -> None:
    argv = ["run", "--out", str(tmp_path), *SHORT,
            "--set", "faults.outlier_rate=0.05", "--set", "model_error.axis_tilt_deg=3",
            "--set", "path.sweep_deg=45", "--set", "friction_n=1e-1",
            "--set", "initial_tangent=[0, 1, 0]", "--set", "jam_at_s_m=0.2",
            "--set", "delay_compensation=true"]  # fmt: skip
    assert main(argv) == 0
    scenario = json.loads((tmp_path / "scenario.json").read_text())
    assert scenario["faults"]["outlier_rate"] == 0.05
    assert scenario["model_error"]["axis_tilt_deg"] == 3
    assert scenario["path"]["sweep_deg"] == 45
    assert scenario["friction_n"] == 0.1  # YAML 1.1 reads 1e-1 as text: read as a number
    assert scenario["initial_tangent"] == [0, 1, 0]
    assert scenario["jam_at_s_m"] == 0.2
    assert scenario["delay_compensation"] is True


def test_set_null_clears_an_optional_field(tmp_path: Path) -> None:
    data = scenario_to_dict(load_scenario(None))
    data["jam_at_s_m"] = 0.3
    source = tmp_path / "jammed.yaml"
    source.write_text(json.dumps(data))
    out = tmp_path / "run"
    assert main(["run", str(source), "--out", str(out), *SHORT, "--set", "jam_at_s_m=null"]) == 0
    assert json.loads((out / "scenario.json").read_text())["jam_at_s_m"] is None


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("faults.outlier_rate=abc", "--set faults.outlier_rate='abc': must be a number"),
        ("faults.outlier_rte=0.1", "--set faults.outlier_rte=0.1: unknown key"),
        ("nope=1", "--set nope=1: unknown scenario field"),
        ("model_error.axis_tilt_deg=99", "--set model_error.axis_tilt_deg=99: must be"),
        ("path.sweep_deg=[1", "--set path.sweep_deg='[1': not a YAML value"),
        ("robot.tool_frame=x", "--set robot.tool_frame='x': 'robot': no such nested field"),
        ("friction_n", "--set='friction_n': expected KEY=VALUE"),
        ("mode=manual", "--set mode='manual': also given as --mode"),
    ],
)
def test_set_errors_are_one_line_naming_the_option_and_field(
    setting: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--out", str(tmp_path), "--mode", "auto", *SHORT, "--set", setting]
    assert main(argv) == 2
    err = _one_line_error(capsys)
    assert message in err
    assert not (tmp_path / "scenario.json").exists()  # nothing ran


def test_set_error_names_the_scenario_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--out", str(tmp_path), *SHORT, "--set", "faults.nan_rate=2"]) == 2
    assert "(scenario field faults.nan_rate)" in _one_line_error(capsys)


def test_missing_quadprog_is_one_line_naming_the_extra(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "quadprog", None)  # import quadprog -> ImportError
    assert main(["run", "--out", str(tmp_path), *SHORT, "--solver", "quadprog"]) == 2
    err = _one_line_error(capsys)
    assert err.startswith("predforce: error: --solver='quadprog': the quadprog package is not")
    assert "pip install 'predforce[quadprog]'" in err
    # the same from a scenario's solver field, and from Python
    assert main(["run", "--out", str(tmp_path), *SHORT, "--set", "solver=quadprog"]) == 2
    assert "solver='quadprog'" in _one_line_error(capsys)
    with pytest.raises(ConfigError, match=r"predforce\[quadprog\]") as error:
        simulate(load_scenario(None).with_overrides(solver="quadprog", duration_s=0.01))
    assert error.value.field == "solver"


@pytest.mark.parametrize("name", ["osqp", "daqp"])
def test_a_missing_core_solver_is_a_config_error(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ConfigError, match=f"dependency of predforce: pip install {name}") as error:
        make_solver(name, 7)
    assert error.value.field == "solver"


def test_simulate_takes_a_str_out_dir(tmp_path: Path) -> None:
    out = str(tmp_path / "runs" / "x")
    simulate(load_scenario(None).with_overrides(duration_s=0.02), out_dir=out)
    assert {"metrics.json", "log.csv", "scenario.json"} <= {p.name for p in Path(out).iterdir()}


def test_progress_ends_full_when_the_run_completes_early() -> None:
    data = scenario_to_dict(load_scenario(None))
    data["path"]["sweep_deg"] = 10.0
    calls: list[tuple[int, int]] = []
    result = simulate(scenario_from_dict(data), progress=lambda k, n: calls.append((k, n)))
    assert result.metrics["completed"]
    cycles = result.metrics["cycles"]
    assert cycles < calls[0][1]  # it ended before the duration
    assert calls[-1] == (cycles, cycles)


def test_summary_of_an_operated_run_names_operator_switch_and_supervisor() -> None:
    metrics = {
        "scenario": "hinge-panel", "mode": "hybrid", "completed": False, "operator": "assisted",
        "switch_transitions": [
            {"t_s": 0.5 * i, "state": "shared", "source": "auto", "cause": f"c{i}"}
            for i in range(8)
        ],
        "supervisor_events": [
            {"t_s": 0.512, "cause": "force_limit", "action": "relax", "detail": "|F| = 9.0 N"},
            {"t_s": 0.652, "cause": "force_limit", "action": "relax", "detail": "|F| = 9.1 N"},
            {"t_s": 2.0, "cause": "stale_measurement", "action": "hold", "detail": "0.06 s"},
        ],
        "device_events": 3,
        "stall_reason": "stalled at s = 0.05 m",
    }  # fmt: skip
    notes = format_summary(metrics).splitlines()[-5:]
    assert notes[0] == "operator: assisted"
    assert notes[1].startswith("switch: 8 transitions: 0.00 s shared (auto, c0); 0.50 s")
    assert notes[1].endswith("; ... 2 more in metrics.json")
    assert notes[2] == (
        "supervisor: 3 events: force_limit x2 (relax, first at 0.51 s: |F| = 9.0 N); "
        "stale_measurement x1 (hold, first at 2.00 s: 0.06 s)"
    )
    assert notes[3].startswith("device events: 3")
    assert notes[4] == "not completed: stalled at s = 0.05 m"
    assert "operator" not in format_summary({"mode": "auto", "operator": None})
