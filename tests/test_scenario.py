"""Scenario loading and validation: clear errors naming the field and the value."""

from __future__ import annotations

import json
import re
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


@pytest.mark.parametrize(
    ("estimator", "params", "field"),
    [
        ("circle", {"foo": 1}, "estimator_params.foo"),
        ("circle", {"max_turn_rad": 5}, "estimator_params.max_turn_rad"),
        ("circle", {"min_straightness": 2}, "estimator_params.min_straightness"),
        ("window", {"flip_confirm_samples": 2.5}, "estimator_params.flip_confirm_samples"),
        ("displacement", {"window_m": 0.05}, "estimator_params.window_m"),
        ("circle", {"initial_tangent": 1}, "estimator_params.initial_tangent"),
    ],
)
def test_estimator_params_are_checked_at_load(estimator: str, params: dict, field: str) -> None:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict({"path": PATH, "estimator": estimator, "estimator_params": params})
    assert info.value.field == field
    good = {"max_turn_rad": 1.0, "flip_confirm_samples": 2, "window_m": 0.05}
    assert scenario_from_dict({"path": PATH, "estimator_params": good}).estimator_params == good


def test_a_model_error_that_makes_a_kink_is_rejected_at_load() -> None:
    # two 45 deg corners 12 mm apart pass (45 deg within 10 mm); a radius error of -0.5
    # brings them 6 mm apart: a 90 deg kink on the true path
    corner = [0.5 + 0.012 * 0.5**0.5, 0.012 * 0.5**0.5, 0.3]
    bend = {
        "type": "polyline",
        "points": [[0.4, 0, 0.3], [0.5, 0, 0.3], corner, [corner[0], corner[1] + 0.1, 0.3]],
    }
    assert scenario_from_dict({"path": bend, "model_error": {"radius_error_ratio": 0.5}})
    with pytest.raises(ConfigError, match=r"turns 90\.0 deg") as info:
        scenario_from_dict({"path": bend, "model_error": {"radius_error_ratio": -0.5}})
    assert info.value.field == "path (with model_error).points[1]"


def test_a_number_yaml_reads_as_text_gets_a_hint(tmp_path: Path) -> None:
    path_line = "path: {type: slide, start: [0.4, 0, 0.3], direction: [0, 1, 0], length_m: 0.2}\n"
    bad = tmp_path / "bad.yaml"
    for line, field, fixed in [
        ("target_force_n: 1e1", "target_force_n", "1.0e+1"),
        ("target_force_n: 1.0e1", "target_force_n", "1.0e+1"),
        ("estimator_params: {window_m: 5e-2}", "estimator_params.window_m", "5.0e-2"),
        ("initial_tangent: [0, 1e0, 0]", "initial_tangent[1]", "1.0e+0"),
    ]:
        bad.write_text(path_line + line + "\n")
        with pytest.raises(ConfigError, match=rf"not text .*write {re.escape(fixed)}\)") as info:
            load_scenario(bad)
        assert info.value.field == field
    good = tmp_path / "good.yaml"
    good.write_text(path_line + "target_force_n: 1.0e+1\n")
    assert load_scenario(good).target_force_n == 10.0
    with pytest.raises(ConfigError, match=r"must be a number$"):
        scenario_from_dict({"path": PATH, "target_force_n": "ten"})


def test_non_text_and_unreadable_files_are_config_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    binary = tmp_path / "s.yaml"
    binary.write_bytes(b"path: \xff\xfe\x00")
    with pytest.raises(ConfigError, match=r"not a UTF-8 text file \(byte 6\)") as info:
        load_scenario(binary)
    assert (info.value.field, info.value.value) == ("scenario", str(binary))
    binary.write_text(json.dumps({"path": PATH}), encoding="utf-8")
    assert load_scenario(binary).path == PATH
    read_text = Path.read_text

    def denied(self: Path, *args: object, **kwargs: object) -> str:
        if self == binary:
            raise PermissionError(13, "Permission denied", str(self))
        return read_text(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "read_text", denied)
    with pytest.raises(ConfigError, match="cannot read it: Permission denied") as info:
        load_scenario(binary)
    assert info.value.field == "scenario"
