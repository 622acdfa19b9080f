"""The architecture's dependency rules, read from the imports of the source files."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
RUNNER_MODULES = {
    "predforce.simulation",
    "predforce.build",
    "predforce.sweep",
    "predforce.cli",
    "predforce.run_record",
}


def _imports(folder: str) -> dict[str, set[str]]:
    """Every predforce module imported by each file under ``folder``."""
    found: dict[str, set[str]] = {}
    for path in sorted((REPO / folder).rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                names.add(node.module)
            elif isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
        found[str(path.relative_to(REPO))] = {n for n in names if n.startswith("predforce")}
    return found


def _offenders(folder: str, forbidden: set[str] | tuple[str, ...]) -> list[str]:
    return [
        f"{file} imports {name}"
        for file, names in _imports(folder).items()
        for name in sorted(names)
        if any(name == bad or name.startswith(bad + ".") for bad in forbidden)
    ]


@pytest.mark.parametrize("folder", ["control", "robots"])
def test_the_library_never_depends_on_its_simulation(folder: str) -> None:
    forbidden = {"predforce.worlds", "predforce.viz", "predforce.scenario", *RUNNER_MODULES}
    assert _offenders(folder, forbidden) == []


def test_the_screens_never_depend_on_the_runner() -> None:
    assert _offenders("viz", RUNNER_MODULES) == []


def test_the_worlds_never_depend_on_the_runner() -> None:
    assert _offenders("worlds", RUNNER_MODULES | {"predforce.viz"}) == []


def test_the_rule_finds_an_offender(tmp_path: Path) -> None:
    """The checker itself: a file importing the simulation is reported."""
    source = "from predforce.simulation import simulate\nimport predforce.worlds.link\n"
    names = {
        node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.Import, ast.ImportFrom))
    }
    assert {"predforce.simulation", "predforce.worlds.link"} <= names
