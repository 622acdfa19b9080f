"""Scenario loading and validation: clear errors naming the field and the value."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from predforce.errors import ConfigError
from predforce.scenario import (
    DEFAULT_SCENARIO,
    builtin_scenario_names,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
)

PATH = {"type": "slide", "start": [0.4, 0.0, 0.3], "direction": [0, 1, 0], "length_m": 0.2}


def test_builtins_load_and_cover_every_path_type() -> None:
    names = builtin_scenario_names()
    assert DEFAULT_SCENARIO in names
    types = {load_scenario(name).path["type"] for name in names}
    assert {"hinge", "slide", "screw", "spline", "compound"} <= types


def test_default_is_the_panda_hinge_panel_in_auto() -> None:
    scenario = load_scenario(None)
    assert (scenario.robot, scenario.mode, scenario.path["type"]) == ("panda", "auto", "hinge")


def test_defaults_follow_method_5_1() -> None:
    scenario = scenario_from_dict({"path": PATH})
    assert scenario.stiffness_n_per_m == 2000
    assert scenario.target_force_n == 10
    assert scenario.damping_n_s_per_m == 200
    assert scenario.friction_n == 1.0
    assert scenario.mode == "auto"
    assert scenario.duration_s == 20
    assert scenario.dt_s == 0.001
    assert scenario.delay_s == 0.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("stiffness_n_per_m", -5),
        ("stiffness_n_per_m", 0),
        ("stiffness_n_per_m", float("nan")),
        ("target_force_n", "ten"),
        ("damping_n_s_per_m", float("inf")),
        ("friction_n", -0.1),
        ("dt_s", 0.0),
        ("duration_s", True),
        ("delay_s", -1),
        ("mode", "telepathy"),
        ("seed", -1),
        ("estimator", "oracle"),
        ("solver", "cplex"),
    ],
)
def test_bad_values_name_the_field_and_value(field: str, value: object) -> None:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"path": PATH, field: value})
    assert info.value.field == field
    assert field in str(info.value)
    assert repr(value) in str(info.value)


def test_unknown_field_is_rejected_with_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match="stifness_n_per_m") as info:
        scenario_from_dict({"path": PATH, "stifness_n_per_m": 10})
    assert "stiffness_n_per_m" in str(info.value)


def test_missing_path_and_unknown_file() -> None:
    with pytest.raises(ConfigError, match="path"):
        scenario_from_dict({"robot": "panda"})
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario("/nonexistent/scenario.yaml")


def test_json_and_yaml_files_load(tmp_path: Path) -> None:
    json_file = tmp_path / "s.json"
    json_file.write_text(json.dumps({"path": PATH, "target_force_n": 7}))
    assert load_scenario(json_file).target_force_n == 7
    yaml_file = tmp_path / "s.yaml"
    yaml_file.write_text(
        "path: {type: slide, start: [0.4, 0, 0.3], direction: [0, 1, 0], length_m: 0.2}\n"
    )
    assert load_scenario(yaml_file).name == "s"
    broken = tmp_path / "broken.yaml"
    broken.write_text("path: [unclosed\n")
    with pytest.raises(ConfigError, match="YAML"):
        load_scenario(broken)


def test_round_trip_and_overrides() -> None:
    scenario = load_scenario("hinge-panel-tilted")
    again = scenario_from_dict(scenario_to_dict(scenario))
    assert again == scenario
    changed = scenario.with_overrides(mode="auto", robot="ur5", delay_s=0.5, seed=None)
    assert (changed.mode, changed.robot, changed.delay_s, changed.seed) == ("auto", "ur5", 0.5, 0)
    with pytest.raises(ConfigError, match="delay_s"):
        scenario.with_overrides(delay_s=-2.0)


@pytest.mark.parametrize(
    ("path", "field"),
    [
        ({"type": "teleport", "points": [[0, 0, 0], [1, 0, 0]]}, "path.type"),
        ({"type": "polyline", "points": [[0.4, 0, 0.3], [float("nan"), 0, 0.3]]}, "path.points[1]"),
        ({"type": "polyline", "points": [[0.4, 0, 0.3], [0.4, 0, 0.3]]}, "path.points"),
        (
            {"type": "slide", "start": [0.4, 0, 0.3], "direction": [0, 0, 0], "length_m": 0.2},
            "path.direction",
        ),
        (
            {
                "type": "hinge",
                "axis_point": [0, 0, 0],
                "axis_direction": [0, 0, 1],
                "start_point": [0, 0, 0.5],
                "sweep_deg": 90,
            },
            "path",
        ),
    ],
)
def test_bad_paths_are_rejected_at_load(path: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"path": path})
    assert info.value.field.startswith(field)


def test_unknown_robot_lists_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match="panda, ur5, ur10, xarm7") as info:
        scenario_from_dict({"path": PATH, "robot": "r2d2"})
    assert info.value.field == "robot"
