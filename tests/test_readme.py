"""The README's promises: its Python example runs as written, CI runs its test command."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.DOTALL)


def test_user_loop_example_runs_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    user_loop = _blocks("python")[0]
    exec(compile(user_loop, "README.md", "exec"), {"__name__": "readme"})
    opened, cross = capsys.readouterr().out.splitlines()
    assert float(re.search(r"opened ([\d.]+) deg", opened).group(1)) > 20.0
    assert float(re.search(r"force along ([\d.]+) N", opened).group(1)) == pytest.approx(
        10.0, abs=0.05
    )
    assert float(re.search(r"max ([\d.]+) N", cross).group(1)) < 0.05


def test_python_example_runs_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    example = _blocks("python")[1]
    exec(compile(example, "README.md", "exec"), {"__name__": "readme"})
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("True ")
    assert float(lines[0].split()[1]) <= 0.05
    along_n = float(re.search(r"force along ([\d.]+) N", lines[1]).group(1))
    assert along_n == pytest.approx(10.0, abs=1e-6)


def test_ci_runs_the_readme_test_command() -> None:
    install_run, install_test = _blocks("bash")[:2]
    assert "predforce run" in install_run
    test_command = install_test.strip()
    assert "pytest" in test_command
    assert test_command in (REPO / ".ci" / "run").read_text()


def test_every_test_the_reliability_table_names_exists() -> None:
    section = README.split("## Reliability", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`(test_\w+)`", section))
    assert len(named) >= 20
    defined = {
        name
        for path in (REPO / "tests").glob("test_*.py")
        for name in re.findall(r"^def (test_\w+)", path.read_text(), flags=re.MULTILINE)
    }
    assert named <= defined, sorted(named - defined)
