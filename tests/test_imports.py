"""Importing the controller library stays light: no plotting, viewer, progress or YAML stack.

A robot's on-board process imports ``predforce.control``; it must not pay for (or need) the
simulation's screens. Each check runs in a fresh interpreter, so modules that other tests
imported do not count.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("matplotlib", "meshcat", "meshcat_shapes", "tqdm", "yaml", "scipy", "tornado")


def _loaded_after(statement: str) -> set[str]:
    """Top-level names of the modules loaded by ``statement`` in a fresh interpreter."""
    code = (
        f"{statement}\nimport json, sys\n"
        "print(json.dumps(sorted({name.split('.')[0] for name in sys.modules})))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.splitlines()[-1]))


@pytest.mark.parametrize(
    "statement",
    [
        "import predforce",
        "import predforce.control",
        "import predforce.control.onboard",
        "from predforce.control.onboard import OnboardLoop, predictive_force_loop",
        "from predforce.control.ground import GroundStation",
    ],
)
def test_the_controller_imports_no_heavy_stack(statement: str) -> None:
    loaded = _loaded_after(statement)
    assert "matplotlib" not in loaded
    assert "meshcat" not in loaded
    assert sorted(loaded & set(HEAVY)) == []


def test_the_check_sees_a_heavy_import() -> None:
    """The checker itself: an import of matplotlib is seen."""
    assert "matplotlib" in _loaded_after("import matplotlib")
